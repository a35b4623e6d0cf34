// The front end's HTTP/JSON API (docs/http_api.md) as the page uses it: bearer token,
// resumable upload, job events, artifacts. Errors are thrown as Error("CODE: message").

let token = sessionStorage.getItem('scanrig-token') || '';

export function setToken(t) {
  token = t.trim();
  sessionStorage.setItem('scanrig-token', token);
}
export function hasToken() { return token !== ''; }

async function call(method, path, {body, headers = {}, signal} = {}) {
  const res = await fetch(path, {
    method, body, signal,
    headers: {Authorization: `Bearer ${token}`, ...headers},
  });
  if (!res.ok) {
    let text = `HTTP ${res.status}`;
    try {
      const e = (await res.json()).error;
      text = `${e.code}: ${e.message}`;
    } catch (_) { /* not the error model's body */ }
    const err = new Error(text);
    err.status = res.status;
    throw err;
  }
  return res;
}

async function json(method, path, body) {
  const res = await call(method, path, body === undefined ? {} : {
    body: JSON.stringify(body), headers: {'Content-Type': 'application/json'},
  });
  return res.status === 204 ? null : res.json();
}

export const getJob = (id) => json('GET', `/v1/jobs/${id}`);
export const listJobs = () => json('GET', '/v1/jobs?page_size=20');
export const listTemplates = () => json('GET', '/v1/templates');

async function sha256Hex(bytes) {
  if (!crypto.subtle) throw new Error('the page needs a secure context (https or 127.0.0.1) for SHA-256');
  const digest = new Uint8Array(await crypto.subtle.digest('SHA-256', bytes));
  return Array.from(digest, (b) => b.toString(16).padStart(2, '0')).join('');
}

// Uploads `scan` (Uint8Array, Draco) with its header through a resumable session, in pieces
// so `onProgress(sent, total)` moves; after a failed piece it asks the server what it holds
// and resumes from there. Resolves to the SubmitJobResponse.
export async function submitScan(scan, {landmarksJson, templateName, settingsJson},
                                 onProgress, {chunkBytes = 1 << 20, retries = 5} = {}) {
  const created = await json('POST', '/v1/uploads', {
    landmarks_json: landmarksJson, template_name: templateName, settings_json: settingsJson,
    scan_size: String(scan.length), scan_sha256: await sha256Hex(scan),
  });
  if (created.job && created.job.job_id) return {job: created.job, deduplicated: true};
  const id = created.upload.upload_id;
  let offset = 0, failures = 0;
  onProgress(0, scan.length);
  while (offset < scan.length) {
    const piece = scan.subarray(offset, Math.min(offset + chunkBytes, scan.length));
    try {
      const res = await call('PATCH', `/v1/uploads/${id}`, {
        body: piece,
        headers: {'Upload-Offset': String(offset), 'Content-Type': 'application/offset+octet-stream'},
      });
      offset = Number((await res.json()).committed_bytes);
      failures = 0;
    } catch (e) {
      if (++failures > retries || (e.status && e.status < 500 && e.status !== 409)) throw e;
      await new Promise((r) => setTimeout(r, 500 * failures));
      offset = Number((await json('GET', `/v1/uploads/${id}`)).committed_bytes);
    }
    onProgress(offset, scan.length);
  }
  return json('POST', `/v1/uploads/${id}/finish`);
}

// Reads the job's Server-Sent Events (EventSource cannot send a token, so through fetch) and
// calls onJob(job) for each "job" event; resolves with the last job when the stream ends,
// reconnecting when it ends before the terminal state (max_watch_ms, a dropped connection).
export async function watchJob(id, onJob) {
  const terminal = new Set(['JOB_STATE_SUCCEEDED', 'JOB_STATE_FAILED', 'JOB_STATE_CANCELLED']);
  let last = null;
  for (let attempt = 0; attempt < 100; ++attempt) {
    try {
      const res = await call('GET', `/v1/jobs/${id}/events`);
      const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
      let buffered = '';
      for (;;) {
        const {value, done} = await reader.read();
        if (done) break;
        buffered += value;
        let end;
        while ((end = buffered.indexOf('\n\n')) >= 0) {
          const block = buffered.slice(0, end);
          buffered = buffered.slice(end + 2);
          const event = /^event: (.*)$/m.exec(block);
          const data = /^data: (.*)$/m.exec(block);
          if (event && data && event[1] === 'job') {
            last = JSON.parse(data[1]);
            onJob(last);
          }
        }
      }
    } catch (e) {
      if (e.status && e.status < 500) throw e;
    }
    if (last && terminal.has(last.state)) return last;
    await new Promise((r) => setTimeout(r, 1000));
  }
  return last;
}

export async function artifactBytes(jobId, name) {
  const res = await call('GET', `/v1/jobs/${jobId}/artifacts/${encodeURIComponent(name)}`);
  return res.arrayBuffer();
}
