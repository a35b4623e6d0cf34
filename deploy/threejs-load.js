// Run by deploy/threejs-load.sh: node threejs-load.js THREE_DIR FILE...
// A local HTTP server (127.0.0.1, a free port) serves three.js from THREE_DIR under /three/ and
// each FILE under /file/<n>; headless Chromium opens a page that imports GLTFLoader and
// DRACOLoader from there and, per file, loads it, plays its first animation to the middle and
// renders one frame (where WebGL is available). Everything the page logs as an error or a
// warning, every uncaught exception and every failed request counts against the file.
'use strict';
const fs = require('fs');
const http = require('http');
const path = require('path');
const puppeteer = require('puppeteer-core');

const [threeDir, ...files] = process.argv.slice(2);
const kTypes = {
  '.js': 'text/javascript',
  '.wasm': 'application/wasm',
  '.html': 'text/html',
  '.glb': 'model/gltf-binary',
  '.gltf': 'model/gltf+json',
  '.bin': 'application/octet-stream',
  '.png': 'image/png',
};

const kPage = `<!doctype html><html><body>
<script type="importmap">{"imports": {"three": "/three/build/three.module.js",
                                      "three/addons/": "/three/examples/jsm/"}}</script>
<script type="module">
import * as THREE from 'three';
import {GLTFLoader} from 'three/addons/loaders/GLTFLoader.js';
import {DRACOLoader} from 'three/addons/loaders/DRACOLoader.js';

const draco = new DRACOLoader();
draco.setDecoderPath('/three/examples/jsm/libs/draco/gltf/');
const loader = new GLTFLoader();
loader.setDRACOLoader(draco);

let renderer = null;
try {
  const canvas = document.createElement('canvas');
  canvas.width = canvas.height = 128;
  if (canvas.getContext('webgl2')) {
    renderer = new THREE.WebGLRenderer({canvas, preserveDrawingBuffer: true});
  }
} catch (e) {
  renderer = null;
}

window.loadGltf = async (url) => {
  const gltf = await loader.loadAsync(url);
  const s = {meshes: 0, skinned: 0, bones: new Set(), triangles: 0, vertices: 0,
             normalMaps: 0, tangents: 0, animations: gltf.animations.length, rendered: null};
  gltf.scene.traverse((o) => {
    if (o.isBone) s.bones.add(o.name);
    if (!o.isMesh) return;
    ++s.meshes;
    if (o.isSkinnedMesh) ++s.skinned;
    const g = o.geometry;
    s.vertices += g.attributes.position.count;
    s.triangles += (g.index ? g.index.count : g.attributes.position.count) / 3;
    if (g.attributes.tangent) ++s.tangents;
    const materials = Array.isArray(o.material) ? o.material : [o.material];
    for (const m of materials) if (m.normalMap && m.normalMap.image) ++s.normalMaps;
  });
  if (gltf.animations.length) {
    const mixer = new THREE.AnimationMixer(gltf.scene);
    mixer.clipAction(gltf.animations[0]).play();
    mixer.update(gltf.animations[0].duration / 2);
  }
  if (renderer) {
    const scene = new THREE.Scene();
    scene.add(gltf.scene);
    scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 3));
    const box = new THREE.Box3().setFromObject(gltf.scene);
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    const camera = new THREE.PerspectiveCamera(40, 1, size / 100, size * 10);
    camera.position.copy(centre).add(new THREE.Vector3(0, 0, 1.5 * size));
    camera.lookAt(centre);
    renderer.setClearColor(0x000000, 0);
    renderer.render(scene, camera);
    const gl = renderer.getContext();
    const pixels = new Uint8Array(128 * 128 * 4);
    gl.readPixels(0, 0, 128, 128, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
    let covered = 0;
    for (let i = 3; i < pixels.length; i += 4) if (pixels[i] > 0) ++covered;
    s.rendered = covered / (128 * 128);
  }
  s.bones = s.bones.size;
  return s;
};
window.threeReady = THREE.REVISION;
</script></body></html>`;

function serve() {
  const server = http.createServer((req, res) => {
    const url = decodeURIComponent(req.url.split('?')[0]);
    let file = null;
    if (url === '/') {
      res.writeHead(200, {'Content-Type': 'text/html'});
      res.end(kPage);
      return;
    }
    if (url.startsWith('/three/')) {
      file = path.resolve(threeDir, url.slice('/three/'.length));
      if (!file.startsWith(path.resolve(threeDir) + path.sep)) file = null;
    } else if (url.startsWith('/file/')) {
      // /file/<n>/<name>: FILE n itself, or a resource a .gltf names beside it.
      const [n, ...rest] = url.slice('/file/'.length).split('/');
      const own = files[Number(n)];
      if (own && rest.join('/') === path.basename(own)) {
        file = own;
      } else if (own) {
        file = path.resolve(path.dirname(own), rest.join('/'));
        if (!file.startsWith(path.resolve(path.dirname(own)) + path.sep)) file = null;
      }
    }
    if (url === '/favicon.ico') {
      res.writeHead(204);
      res.end();
      return;
    }
    if (!file) {
      res.writeHead(404);
      res.end();
      return;
    }
    fs.readFile(file, (err, data) => {
      if (err) {
        res.writeHead(404);
        res.end();
        return;
      }
      const type = kTypes[path.extname(file)] || 'application/octet-stream';
      res.writeHead(200, {'Content-Type': type});
      res.end(data);
    });
  });
  return new Promise((resolve) => server.listen(0, '127.0.0.1', () => resolve(server)));
}

(async () => {
  const server = await serve();
  const base = `http://127.0.0.1:${server.address().port}`;
  const browser = await puppeteer.launch({
    executablePath: process.env.SCANRIG_CHROMIUM,
    headless: true,
    // Root in a container: no sandbox. SwiftShader gives WebGL without a GPU.
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
  let failed = false;
  try {
    const page = await browser.newPage();
    let messages = [];
    page.on('console', (m) => {
      if (m.type() === 'error' || m.type() === 'warn' || m.type() === 'warning') {
        messages.push(`${m.type()}: ${m.text()}`);
      }
    });
    page.on('pageerror', (e) => messages.push(`uncaught: ${e.message}`));
    page.on('requestfailed', (r) => messages.push(`request failed: ${r.url()}`));
    page.on('response', (r) => {
      if (r.status() >= 400) messages.push(`HTTP ${r.status()}: ${r.url()}`);
    });
    await page.goto(`${base}/`);
    const revision = await page.waitForFunction(() => window.threeReady, {timeout: 30000});
    console.log(`three.js r${await revision.jsonValue()} in ${await browser.version()}`);
    messages.forEach((m) => console.log(`  page: ${m}`));
    messages = [];
    for (let i = 0; i < files.length; ++i) {
      const name = path.basename(files[i]);
      let line;
      try {
        const s = await page.evaluate((u) => window.loadGltf(u), `${base}/file/${i}/${name}`);
        const render = s.rendered === null ? 'no WebGL'
                                           : `rendered ${(100 * s.rendered).toFixed(1)} % of the frame`;
        line = `loaded, ${s.meshes} meshes (${s.skinned} skinned), ${s.bones} bones, ` +
               `${s.triangles} triangles, ${s.vertices} vertices, ${s.tangents} with tangents, ` +
               `${s.normalMaps} normal maps, ${s.animations} animations, ${render}`;
        if (s.meshes === 0) {
          line = `FAILED: no mesh (${line})`;
        } else if (s.rendered !== null && s.rendered === 0) {
          line = `FAILED: nothing drawn (${line})`;
        }
      } catch (e) {
        line = `FAILED: ${e.message.split('\n')[0]}`;
      }
      if (messages.length && !line.startsWith('FAILED')) {
        line = `FAILED: ${messages.length} console messages (${line})`;
      }
      if (line.startsWith('FAILED')) failed = true;
      console.log(`${files[i]}: ${line}`);
      messages.slice(0, 20).forEach((m) => console.log(`  ${m}`));
      messages = [];
    }
  } finally {
    await browser.close();
    server.close();
  }
  process.exit(failed ? 1 : 0);
})().catch((e) => {
  console.error(`threejs-load.sh: ${e}`);
  process.exit(2);
});
