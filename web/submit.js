// The submit page: choose a scan, see it, place landmarks by clicking on it, upload, watch.
// A click on a joint centre is a ray landmark, the camera's position and the direction through
// the clicked pixel in the scan's own coordinates (the scan is drawn untransformed), which
// registration resolves against the scan's medial surface (docs/pipeline.md, "register"); a
// click on a surface landmark (extremities, face) is the point the ray meets the scan. A joint
// off the medial surface (landmarks.js, `side`) is clicked twice: from the front, then from the
// side, and is the point of the first ray nearest the second (a point landmark).
import * as THREE from 'three';
import {DRACOLoader} from 'three/addons/loaders/DRACOLoader.js';
import {OBJLoader} from 'three/addons/loaders/OBJLoader.js';
import {PLYLoader} from 'three/addons/loaders/PLYLoader.js';
import {mergeGeometries, mergeVertices} from 'three/addons/utils/BufferGeometryUtils.js';

import * as api from './api.js';
import {encodeDraco} from './draco_writer.js';
import {figureSvg, kLandmarks} from './landmarks.js';
import {View} from './scene.js';

const $ = (id) => document.getElementById(id);

export const dracoLoader = new DRACOLoader().setDecoderPath('/vendor/three/examples/jsm/libs/draco/');

// The scan as the service takes it (Draco bytes: a .drc as it is, a .ply or .obj re-encoded
// from its vertices and faces) and as the page draws it.
async function readScan(file) {
  const ext = file.name.toLowerCase().split('.').pop();
  const buffer = await file.arrayBuffer();
  if (ext === 'drc') {
    // The loader hands its buffer over to a worker (detaching it): it decodes a copy.
    const bytes = new Uint8Array(buffer);
    const geometry = await new Promise((resolve, reject) =>
      dracoLoader.parse(buffer.slice(0), resolve, reject));
    return {geometry, bytes};
  }
  let geometry;
  if (ext === 'ply') {
    geometry = new PLYLoader().parse(buffer);
  } else if (ext === 'obj') {
    const parts = [];
    new OBJLoader().parse(new TextDecoder().decode(buffer)).traverse((o) => {
      if (o.isMesh) parts.push(new THREE.BufferGeometry().setAttribute('position', o.geometry.attributes.position));
    });
    if (!parts.length) throw new Error(`${file.name} has no faces`);
    // OBJLoader gives three vertices per face: weld them back into one surface.
    geometry = mergeVertices(mergeGeometries(parts), 1e-7);
  } else {
    throw new Error(`${file.name}: a scan is .drc, .ply or .obj`);
  }
  const index = geometry.index ? Uint32Array.from(geometry.index.array) : null;
  return {geometry, bytes: encodeDraco(geometry.attributes.position.array, index)};
}

// The point of the first ray nearest the second, or null when the two are nearly parallel (a
// second click from the same side says nothing about depth).
function nearestOnFirstRay(first, second) {
  const d1 = first.ray.direction, d2 = second.direction;
  const w = first.ray.origin.clone().sub(second.origin);
  const b = d1.dot(d2), denominator = 1 - b * b;  // unit directions
  if (denominator < 0.25) return null;              // less than 30 degrees apart
  const t = (b * d2.dot(w) - d1.dot(w)) / denominator;
  return first.ray.at(t, new THREE.Vector3());
}

export class SubmitPage {
  constructor() {
    this.view = new View($('submit-canvas'));
    this.scan = null;        // {geometry, bytes, object, name}
    this.rays = new Map();   // name -> {origin, direction, marker} or {point, marker}
    this.skipped = new Set();
    this.current = 0;
    this.pending = null;     // the front ray of a two-view landmark: {origin, direction, line}
    this.markers = new THREE.Group();
    this.view.scene.add(this.markers);
    this.listen();
    this.showCurrent();
  }

  listen() {
    $('scan-file').addEventListener('change', (e) => this.load(e.target.files[0]));
    $('lm-skip').addEventListener('click', () => {
      const lm = kLandmarks[this.current];
      if (lm && !lm.required) this.skipped.add(lm.name);
      this.cancelPending();
      this.advance();
    });
    $('lm-undo').addEventListener('click', () => this.undo());
    $('submit-button').addEventListener('click', () => this.submit());
    // A click (not an orbit drag) places the current landmark.
    let down = null;
    const canvas = this.view.canvas;
    canvas.addEventListener('pointerdown', (e) => { down = [e.clientX, e.clientY]; });
    canvas.addEventListener('pointerup', (e) => {
      if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 4) this.place(e);
      down = null;
    });
  }

  async load(file) {
    if (!file) return;
    $('scan-status').textContent = `reading ${file.name}...`;
    try {
      const {geometry, bytes} = await readScan(file);
      if (this.scan) this.view.scene.remove(this.scan.object);
      let object;
      if (geometry.index) {
        geometry.computeVertexNormals();
        object = new THREE.Mesh(geometry, new THREE.MeshStandardMaterial({color: 0xc8b8a8, roughness: 0.8}));
      } else {
        object = new THREE.Points(geometry, new THREE.PointsMaterial({color: 0xc8b8a8, size: 0.004}));
      }
      this.view.scene.add(object);
      this.view.frameObject(object);
      this.scan = {geometry, bytes, object, name: file.name};
      const faces = geometry.index ? geometry.index.count / 3 : 0;
      $('scan-status').textContent = `${file.name}: ${geometry.attributes.position.count} vertices, ` +
          `${faces} triangles; ${(bytes.length / 1e6).toFixed(2)} MB to upload`;
      this.clearLandmarks();
    } catch (e) {
      $('scan-status').textContent = `cannot read ${file.name}: ${e.message}`;
    }
  }

  // The ray through the clicked pixel; kept only if it meets the scan (a click beside the
  // body is a mistake, not a landmark).
  place(event) {
    const lm = kLandmarks[this.current];
    if (!this.scan || !lm) return;
    const rect = this.view.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((event.clientX - rect.left) / rect.width) * 2 - 1,
                                  -((event.clientY - rect.top) / rect.height) * 2 + 1);
    const caster = new THREE.Raycaster();
    caster.params.Points.threshold = 0.01;
    caster.setFromCamera(ndc, this.view.camera);
    const hit = caster.intersectObject(this.scan.object)[0];
    if (!hit) {
      $('lm-hint').textContent = `that click missed the scan; ${lm.hint}`;
      return;
    }
    const ray = caster.ray.clone();
    if (lm.side && !this.pending) {
      this.beginSideClick(lm, ray, hit.point);
      return;
    }
    let landmark;
    if (lm.side) {
      const point = nearestOnFirstRay(this.pending, ray);
      if (!point) {
        $('lm-hint').textContent = `from the side, please: that click is along the first one; ${lm.hint}`;
        return;
      }
      this.cancelPending();
      landmark = {point: point.toArray()};
    } else {
      landmark = lm.surface ? {point: hit.point.toArray()}
          : {origin: ray.origin.toArray(), direction: ray.direction.toArray()};
    }
    this.removeRay(lm.name);
    const marker = new THREE.Mesh(new THREE.SphereGeometry(0.008),
                                  new THREE.MeshBasicMaterial({color: lm.required ? 0xff5533 : 0x33aaff}));
    marker.position.fromArray(landmark.point || hit.point.toArray());
    this.markers.add(marker);
    this.rays.set(lm.name, {...landmark, marker});
    this.skipped.delete(lm.name);
    this.advance();
  }

  // The front click of a two-view landmark: its ray drawn through the body, the view turned
  // to the side, where the next click says how deep along that ray the joint is.
  beginSideClick(lm, ray, hit) {
    const line = new THREE.Line(
        new THREE.BufferGeometry().setFromPoints([hit, ray.at(ray.origin.distanceTo(hit) + 0.6, new THREE.Vector3())]),
        new THREE.LineBasicMaterial({color: 0xffdd33, depthTest: false}));
    line.renderOrder = 1;  // drawn through the body, whose inside it crosses
    this.markers.add(line);
    this.pending = {ray, line};
    this.view.frameObject(this.scan.object, lm.side);
    $('lm-hint').textContent = `now from the ${lm.side > 0 ? 'left' : 'right'} side: click where ` +
        `along the yellow line the ${lm.hint} is`;
  }

  cancelPending() {
    if (!this.pending) return;
    this.markers.remove(this.pending.line);
    this.pending = null;
    this.view.frameObject(this.scan.object);
  }

  removeRay(name) {
    const r = this.rays.get(name);
    if (r) this.markers.remove(r.marker);
    this.rays.delete(name);
  }

  undo() {
    // Back to the previous landmark offered, removing its ray; or, half-way through a two-view
    // landmark, back to its first click.
    if (this.pending) {
      this.cancelPending();
      this.showCurrent();
      return;
    }
    this.current = Math.max(0, this.current - 1);
    this.removeRay(kLandmarks[this.current].name);
    this.skipped.delete(kLandmarks[this.current].name);
    this.showCurrent();
  }

  clearLandmarks() {
    this.cancelPending();
    for (const name of [...this.rays.keys()]) this.removeRay(name);
    this.skipped.clear();
    this.current = 0;
    this.showCurrent();
  }

  advance() {
    // The next landmark neither placed nor skipped, in the guided order.
    let next = this.current + 1;
    while (next < kLandmarks.length &&
           (this.rays.has(kLandmarks[next].name) || this.skipped.has(kLandmarks[next].name))) ++next;
    this.current = next;
    this.showCurrent();
  }

  missingRequired() {
    return kLandmarks.filter((l) => l.required && !this.rays.has(l.name)).map((l) => l.name);
  }

  showCurrent() {
    const lm = kLandmarks[this.current];
    $('lm-name').textContent = lm ? `${lm.name}${lm.required ? ' (required)' : ''}` : 'all offered';
    $('lm-hint').textContent = lm ? `click on the scan over the ${lm.hint}` : 'every landmark was offered';
    $('lm-figure').innerHTML = figureSvg(lm ? lm.name : '');
    $('lm-skip').disabled = !lm || lm.required;
    $('lm-list').innerHTML = kLandmarks.map((l, i) => {
      const state = this.rays.has(l.name) ? 'placed' : this.skipped.has(l.name) ? 'skipped' : '';
      return `<li class="${state} ${i === this.current ? 'current' : ''} ${l.required ? 'required' : ''}">${l.name}</li>`;
    }).join('');
    const missing = this.missingRequired();
    $('submit-button').disabled = !this.scan || missing.length > 0;
    $('submit-status').textContent = !this.scan ? 'choose a scan first'
        : missing.length ? `required before submit: ${missing.join(', ')}` : 'ready to submit';
  }

  landmarksJson() {
    const points = {}, rays = {};
    for (const [name, r] of this.rays) {
      if (r.point) points[name] = r.point;
      else rays[name] = {origin: r.origin, direction: r.direction};
    }
    return JSON.stringify({units: 'm', points, rays});
  }

  async submit() {
    $('submit-button').disabled = true;
    const bar = $('upload-progress');
    try {
      const made = await api.submitScan(this.scan.bytes, {
        landmarksJson: this.landmarksJson(),
        templateName: $('template').value,
        settingsJson: $('settings').value.trim(),
      }, (sent, total) => {
        bar.max = total;
        bar.value = sent;
        $('upload-status').textContent = `${(sent / 1e6).toFixed(2)} of ${(total / 1e6).toFixed(2)} MB`;
      });
      const id = made.job.job_id;
      $('job-status').textContent = `job ${id} queued`;
      const last = await api.watchJob(id, (job) => this.showJob(job));
      if (last && last.state === 'JOB_STATE_SUCCEEDED') {
        $('job-link').innerHTML = `<a href="#view/${id}" id="view-link">view the avatar</a>`;
      }
    } catch (e) {
      $('job-status').textContent = `submit failed: ${e.message}`;
      $('submit-button').disabled = false;
    }
  }

  showJob(job) {
    const p = job.progress || {};
    const stage = p.stage ? `${p.stage} ${(100 * (p.fraction || 0)).toFixed(0)} %` : '';
    $('job-stage').value = p.fraction || 0;
    let text = `job ${job.job_id}: ${job.state.replace('JOB_STATE_', '')} ${stage} ${p.message || ''}`;
    if (job.error && job.error.message) text += ` (${job.error.code}: ${job.error.message})`;
    $('job-status').textContent = text;
    $('job-status').dataset.state = job.state;
  }
}
