// The upload page: a recording dropped here (or chosen) is sent to POST /api/upload with a
// progress bar; the server passes it to the gRPC upload, with its limits and idempotency:
// the request id is derived from the file and the options, so sending the same file with
// the same options again gives the same job.
'use strict';

(async () => {
  const { el, status } = MN;
  const session = await MN.start('upload');
  const main = document.getElementById('main');
  if (!session.roles.submit) {
    main.prepend(el('h1', { text: 'Upload' }), el('p', { class: 'error', id: 'no-submit', text: 'This token may not submit jobs (it lacks the submit role).' }));
    status('');
    return;
  }
  const file = el('input', { type: 'file', id: 'file', accept: '.c3d,.csv,.trc,.txt' });
  const fit = el('select', { id: 'fit' }, ...['auto', 'none', 'varpro', 'sa-aco', 'lm'].map((f) => el('option', { value: f, text: f })));
  const labels = el('input', { id: 'labels', placeholder: 'key=value, key=value' });
  const bar = el('progress', { id: 'upload-progress', max: 100, value: 0, 'aria-label': 'upload progress' });
  const pct = el('span', { id: 'upload-pct', class: 'pct', text: '' });
  const drop = el('div', { class: 'drop', id: 'drop', tabindex: 0, text: 'Drop a C3D, CSV or TRC file here, or choose one:' }, el('br'), file);
  const form = el('form', { class: 'filters', id: 'upload-form' },
    el('label', {}, 'Fit', fit), el('label', {}, 'Labels', labels),
    el('button', { type: 'submit', id: 'upload-button', text: 'Upload and analyse' }));
  main.prepend(el('h1', { text: 'Upload' }), drop, form, el('p', {}, bar, ' ', pct));
  status('');
  let chosen = null;
  file.addEventListener('change', () => { chosen = file.files[0] || null; });
  drop.addEventListener('dragover', (ev) => { ev.preventDefault(); drop.classList.add('over'); });
  drop.addEventListener('dragleave', () => drop.classList.remove('over'));
  drop.addEventListener('drop', (ev) => {
    ev.preventDefault();
    drop.classList.remove('over');
    chosen = ev.dataTransfer.files[0] || null;
    if (chosen) status('Chosen: ' + chosen.name);
  });

  async function requestId(f, query) {
    const text = [f.name, f.size, f.lastModified, query].join('\n');
    const digest = await crypto.subtle.digest('SHA-256', new TextEncoder().encode(text));
    return Array.from(new Uint8Array(digest), (b) => b.toString(16).padStart(2, '0')).join('').slice(0, 64);
  }

  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    if (!chosen) {
      status('Choose or drop a file first.', true);
      return;
    }
    // The server's --max-upload-mb (from /api/session): a larger file is refused here, unsent.
    if (typeof session.max_upload_bytes === 'number' && chosen.size > session.max_upload_bytes) {
      status(`${chosen.name} is ${chosen.size} bytes; this server accepts at most ${session.max_upload_bytes} (--max-upload-mb). Not sent.`, true);
      return;
    }
    const q = new URLSearchParams({ file_name: chosen.name, fit: fit.value });
    for (const kv of labels.value.split(',').map((s) => s.trim()).filter(Boolean)) q.append('label', kv);
    q.set('request_id', await requestId(chosen, q.toString()));
    const xhr = new XMLHttpRequest();
    xhr.open('POST', '/api/upload?' + q);
    xhr.setRequestHeader('X-CSRF-Token', session.csrf);
    xhr.setRequestHeader('Content-Type', 'application/octet-stream');
    xhr.upload.addEventListener('progress', (e) => {
      if (!e.lengthComputable) return;
      bar.value = Math.round(100 * e.loaded / e.total);
      pct.textContent = bar.value + ' %';
    });
    xhr.addEventListener('load', () => {
      let body = {};
      try {
        body = JSON.parse(xhr.responseText);
      } catch (e) {
        body = { error: xhr.responseText };
      }
      if (xhr.status !== 200) {
        status('Upload refused: ' + (body.error || 'HTTP ' + xhr.status), true);
        return;
      }
      bar.value = 100;
      pct.textContent = '100 %';
      location.assign('/' + body.name);
    });
    xhr.addEventListener('error', () => status('Upload failed: the connection broke.', true));
    status('Uploading ' + chosen.name + '…');
    xhr.send(chosen);
  });
})();
