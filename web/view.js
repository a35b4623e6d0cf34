// The view page of a finished job: the avatar skinned and walking, a level switch (avatar.glb
// is level 0, the control mesh; avatar_L<n>.glb the reconstruction levels), the level-3 heat
// map, the per-level error table and plot, and every artifact to download.
//
// The walk is the service's: every glb of a job carries the clip "walk" (docs/pipeline.md,
// "export"), which the page plays on whichever level is shown; a file without a clip (a job run
// with export.walk_clip off) stands still, and the status line says so.
import * as THREE from 'three';
import {GLTFLoader} from 'three/addons/loaders/GLTFLoader.js';
import {PLYLoader} from 'three/addons/loaders/PLYLoader.js';

import * as api from './api.js';
import {View} from './scene.js';
import {dracoLoader} from './submit.js';

const $ = (id) => document.getElementById(id);

const mm = (m) => (m === undefined ? '' : (1000 * m).toFixed(3));

export class ViewPage {
  constructor() {
    this.view = new View($('view-canvas'));
    this.loader = new GLTFLoader().setDRACOLoader(dracoLoader);
    this.levels = new Map();   // level key -> {object, mixer}
    this.shown = null;
    this.view.onFrame.push((dt) => this.shown && this.shown.mixer && this.shown.mixer.update(dt));
    for (const b of document.querySelectorAll('#level-buttons button')) {
      b.addEventListener('click', () => this.show(b.dataset.level));
    }
  }

  async open(jobId) {
    this.jobId = jobId;
    for (const {object} of this.levels.values()) this.view.scene.remove(object);
    this.levels.clear();
    this.shown = null;
    $('view-status').textContent = `loading job ${jobId}...`;
    this.job = await api.getJob(jobId);
    if (this.job.state !== 'JOB_STATE_SUCCEEDED') {
      $('view-status').textContent = `job ${jobId} is ${this.job.state.replace('JOB_STATE_', '')}`;
      return;
    }
    this.names = new Set(this.job.artifacts.map((a) => a.name));
    this.showDownloads();
    this.showErrors();
    await this.show('0');
    this.view.frameObject(this.shown.object);
  }

  // The file a level is drawn from: the Draco one when there is one (a third of the bytes).
  levelFile(level) {
    if (level === '0') return 'avatar.glb';
    if (level === 'heat') return 'heatmap_L3.ply';
    const draco = `avatar_L${level}.draco.glb`;
    return this.names.has(draco) ? draco : `avatar_L${level}.glb`;
  }

  async load(level) {
    const name = this.levelFile(level);
    if (!this.names.has(name)) throw new Error(`the job has no ${name}`);
    const bytes = await api.artifactBytes(this.jobId, name);
    if (level === 'heat') {
      // The level-3 surface in the scan's pose, coloured by its distance to the scan.
      const geometry = new PLYLoader().parse(bytes);
      geometry.computeVertexNormals();
      const object = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({vertexColors: true}));
      return {object, mixer: null, clip: null};
    }
    const gltf = await this.loader.parseAsync(bytes, '');
    const clip = gltf.animations.find((a) => a.name === 'walk') || gltf.animations[0] || null;
    if (!clip) return {object: gltf.scene, mixer: null, clip: null};
    const mixer = new THREE.AnimationMixer(gltf.scene);
    mixer.clipAction(clip).play();
    return {object: gltf.scene, mixer, clip: {name: clip.name, seconds: clip.duration}};
  }

  async show(level) {
    $('view-status').textContent = `loading ${this.levelFile(level)}...`;
    const started = performance.now();
    try {
      if (!this.levels.has(level)) this.levels.set(level, await this.load(level));
    } catch (e) {
      $('view-status').textContent = `cannot show ${level}: ${e.message}`;
      return;
    }
    if (this.shown) this.view.scene.remove(this.shown.object);
    this.shown = this.levels.get(level);
    this.view.scene.add(this.shown.object);
    for (const b of document.querySelectorAll('#level-buttons button')) {
      b.classList.toggle('active', b.dataset.level === level);
    }
    const {clip} = this.shown;
    const playing = clip ? `, playing its clip "${clip.name}" (${clip.seconds.toFixed(2)} s)`
        : level === 'heat' ? '' : ', which has no clip';
    $('view-status').textContent =
        `${this.levelFile(level)}${playing} in ${(performance.now() - started).toFixed(0)} ms`;
    $('view-status').dataset.level = level;
  }

  showDownloads() {
    const list = $('downloads');
    list.innerHTML = '';
    for (const a of this.job.artifacts) {
      const li = document.createElement('li');
      const button = document.createElement('button');
      button.textContent = a.name;
      button.addEventListener('click', async () => {
        const url = URL.createObjectURL(new Blob([await api.artifactBytes(this.jobId, a.name)]));
        const link = Object.assign(document.createElement('a'), {href: url, download: a.name});
        link.click();
        setTimeout(() => URL.revokeObjectURL(url), 10000);
      });
      li.append(button, ` ${(Number(a.size) / 1e6).toFixed(2)} MB`);
      list.append(li);
    }
  }

  // The table and plot of the job's per-level report (docs/pipeline.md, "evaluate"): each
  // level's distance to the scan (forward) and the scan's to it (backward), mean and RMS.
  showErrors() {
    const rows = (this.job.levels || []).map((l) => ({name: l.name, m: l.metrics}));
    $('error-table').innerHTML =
        '<tr><th>level</th><th>triangles</th><th>mean mm</th><th>RMS mm</th>' +
        '<th>back mean mm</th><th>back RMS mm</th><th>max mm</th></tr>' +
        rows.map(({name, m}) => `<tr><td>${name}</td><td>${m.triangles}</td>` +
            `<td>${mm(m['forward.mean_m'])}</td><td>${mm(m['forward.rms_m'])}</td>` +
            `<td>${mm(m['backward.mean_m'])}</td><td>${mm(m['backward.rms_m'])}</td>` +
            `<td>${mm(m['hausdorff_m'])}</td></tr>`).join('');
    $('error-plot').innerHTML = errorPlot(rows.filter((r) => /^L\d$/.test(r.name)));
  }
}

// Mean and RMS per level in both directions as an SVG line plot, millimetres.
function errorPlot(rows) {
  if (!rows.length) return '';
  const w = 360, h = 200, left = 40, bottom = 24, top = 10;
  const series = [
    ['forward.mean_m', 'mean', '#e07040', ''], ['forward.rms_m', 'RMS', '#e0c040', ''],
    ['backward.mean_m', 'back mean', '#40a0e0', '4 3'], ['backward.rms_m', 'back RMS', '#60e0a0', '4 3'],
  ];
  const top_mm = Math.max(...rows.flatMap(({m}) => series.map(([k]) => 1000 * (m[k] || 0)))) * 1.1 || 1;
  const x = (i) => left + (i * (w - left - 10)) / Math.max(rows.length - 1, 1);
  const y = (v) => top + (h - top - bottom) * (1 - v / top_mm);
  const parts = [`<line x1="${left}" y1="${y(0)}" x2="${w - 10}" y2="${y(0)}" class="axis"/>`,
                 `<line x1="${left}" y1="${top}" x2="${left}" y2="${y(0)}" class="axis"/>`,
                 `<text x="2" y="${top + 8}">${top_mm.toFixed(2)} mm</text>`,
                 `<text x="2" y="${y(0)}">0</text>`];
  rows.forEach((r, i) => parts.push(`<text x="${x(i) - 6}" y="${h - 6}">${r.name}</text>`));
  series.forEach(([key, label, colour, dash], s) => {
    const points = rows.map(({m}, i) => `${x(i)},${y(1000 * (m[key] || 0))}`).join(' ');
    parts.push(`<polyline points="${points}" fill="none" stroke="${colour}" stroke-dasharray="${dash}" stroke-width="2"/>`);
    parts.push(`<text x="${w - 90}" y="${top + 12 + 12 * s}" style="fill: ${colour}">${label}</text>`);
  });
  return `<svg viewBox="0 0 ${w} ${h}" class="plot">${parts.join('')}</svg>`;
}
