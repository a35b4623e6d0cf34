// The page's entry: the token field and the three pages by URL fragment (#submit, #jobs,
// #view/<job_id>). Plain ES modules, three.js from /vendor/three/ (see index.html).
import * as api from './api.js';
import {SubmitPage} from './submit.js';
import {ViewPage} from './view.js';

const $ = (id) => document.getElementById(id);
let submit = null, view = null;

async function showJobs() {
  const {jobs} = await api.listJobs();
  $('jobs-table').innerHTML = '<tr><th>job</th><th>state</th><th>stage</th><th>created</th></tr>' +
      jobs.map((j) => `<tr><td><a href="#view/${j.job_id}">${j.job_id}</a></td>` +
          `<td>${j.state.replace('JOB_STATE_', '')}</td><td>${(j.progress || {}).stage || ''}</td>` +
          `<td>${new Date(Number(j.created_ms)).toLocaleString()}</td></tr>`).join('');
}

async function route() {
  const [page, arg] = (location.hash.slice(1) || 'submit').split('/');
  for (const s of document.querySelectorAll('.page')) s.classList.toggle('shown', s.id === `page-${page}`);
  try {
    if (page === 'submit') submit ||= new SubmitPage();
    if (page === 'view' && arg) {
      view ||= new ViewPage();
      await view.open(arg);
    }
    if (page === 'jobs') await showJobs();
  } catch (e) {
    console.warn(`${page}: ${e.message}`);
  }
}

async function loadTemplates() {
  if (!api.hasToken()) return;
  try {
    const {templates} = await api.listTemplates();
    $('template').innerHTML = templates.map((t) => `<option title="${t.description}">${t.name}</option>`).join('');
  } catch (e) {
    console.warn(`templates: ${e.message}`);
  }
}

$('token').value = sessionStorage.getItem('scanrig-token') || '';
$('token').addEventListener('change', (e) => {
  api.setToken(e.target.value);
  loadTemplates();
  route();
});
window.addEventListener('hashchange', route);
loadTemplates();
route();
// For the browser test and the curious: the pages' objects.
window.scanrig = {get submit() { return submit; }, get view() { return view; }};
