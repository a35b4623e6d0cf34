// A three.js view in a canvas, shared by the submit and view pages: renderer, lights, a
// perspective camera orbiting what is shown, a render loop with per-frame callbacks.
import * as THREE from 'three';
import {OrbitControls} from 'three/addons/controls/OrbitControls.js';

export class View {
  constructor(canvas) {
    this.canvas = canvas;
    // preserveDrawingBuffer: the browser test reads the drawn pixels back.
    this.renderer = new THREE.WebGLRenderer({canvas, antialias: true, preserveDrawingBuffer: true});
    this.renderer.setPixelRatio(1);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x20242a);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(1, 2, 3);
    this.scene.add(sun);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01, 100);
    this.controls = new OrbitControls(this.camera, canvas);
    this.timer = new THREE.Timer();
    this.onFrame = [];
    this.resize();
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.renderer.setAnimationLoop(() => this.frame());
  }

  resize() {
    const w = this.canvas.clientWidth || 640, h = this.canvas.clientHeight || 480;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  // Looks at `object` from the front (+Z, where subjects face), or with `side` +1 / -1 from
  // +X / -X (the subject's left / right), the whole of it in view.
  frameObject(object, side = 0) {
    const box = new THREE.Box3().setFromObject(object);
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    const [across, depth] = side ? [size.z, size.x] : [size.x, size.z];
    const fov = THREE.MathUtils.degToRad(this.camera.fov);
    const distance = 1.15 * Math.max(size.y, across / this.camera.aspect) / (2 * Math.tan(fov / 2)) +
                     depth / 2;
    this.camera.position.set(centre.x + side * distance, centre.y, centre.z + (side ? 0 : distance));
    this.camera.near = distance / 100;
    this.camera.far = distance * 10;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(centre);
    this.controls.update();
    this.camera.updateMatrixWorld();  // a click before the next frame casts from the new view
  }

  frame() {
    this.timer.update();
    const dt = this.timer.getDelta();
    for (const f of this.onFrame) f(dt);
    this.renderer.render(this.scene, this.camera);
  }
}
