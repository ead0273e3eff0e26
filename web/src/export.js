// Results that leave the page: the run as CSV (the core's writer: the
// bytes of `snake-cli run` of the scenario TOML), the scenario as TOML, the
// view as PNG, a WebM recording of the view; loading a TOML scenario (file
// picker or drop), a link holding every setting (the scenario TOML,
// deflated, in the URL's fragment, plus the view), the joint plots, the
// plots' data, and the list of keyboard shortcuts. No physics and no
// number formatting of results here: the CSV is made by the wasm build.

import { JointPlots, addDataButton, columnsCsv } from './plots.js';

const $ = (id) => document.getElementById(id);

/** Offers `data` (text, bytes or a Blob) as a download named `name`. */
export function download(name, data, type = 'application/octet-stream') {
  const blob = data instanceof Blob ? data : new Blob([data], { type });
  const url = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  a.hidden = true;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

// ------------------------------------------------------------ the link

function toBase64Url(bytes) {
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(s).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
}

function fromBase64Url(text) {
  const s = atob(text.replace(/-/g, '+').replace(/_/g, '/'));
  return Uint8Array.from(s, (c) => c.charCodeAt(0));
}

async function pipe(bytes, stream) {
  const out = new Response(new Blob([bytes]).stream().pipeThrough(stream));
  return new Uint8Array(await out.arrayBuffer());
}

/** The scenario TOML deflated (raw DEFLATE, RFC 1951) in base64url. */
export async function encodeScenario(toml) {
  const packed = await pipe(new TextEncoder().encode(toml), new CompressionStream('deflate-raw'));
  return toBase64Url(packed);
}

export async function decodeScenario(text) {
  const bytes = await pipe(fromBase64Url(text), new DecompressionStream('deflate-raw'));
  return new TextDecoder().decode(bytes);
}

// ------------------------------------------------------------ messages

/** A scenario file's refusal in the page's words: where (line, key) and
 * why, without the TOML excerpt. */
export function loadErrorWords(message, text, name) {
  let rest = message.startsWith(`${name}`) ? message.slice(name.length) : message;
  let line = null;
  const colon = rest.match(/^:(\d+): /);
  if (colon) {
    line = Number(colon[1]);
    rest = rest.slice(colon[0].length);
  } else {
    rest = rest.replace(/^: /, '');
  }
  const at = rest.match(/^TOML parse error at line (\d+), column \d+\s*/);
  if (at) {
    line = Number(at[1]);
    rest = rest.slice(at[0].length);
  }
  // Drop the excerpt ("  |", "2 | cm = 3", "  | ^^").
  const why = rest
    .split('\n')
    .filter((l) => !/^\s*\d*\s*\|/.test(l))
    .join(' ')
    .replace(/\s+/g, ' ')
    .trim();
  let key = (why.match(/\b([a-z_]+\.[a-z_0-9]+)\b/) || [])[1] || null;
  const unknown = why.match(/unknown key `([^`]+)`/);
  if (unknown) {
    const section = line ? sectionAt(text, line) : '';
    key = section ? `${section}.${unknown[1]}` : unknown[1];
  }
  if (line === null && key) line = keyLine(text, key);
  const where = [line ? `line ${line}` : null, key ? `key ${key}` : null].filter(Boolean).join(', ');
  return `Could not load ${name}${where ? ` (${where})` : ''}: ${why.replace(/^[a-z_]+\.[a-z_0-9]+ = \S+: /, '')}. Nothing was changed: the simulation goes on with the settings in force.`;
}

/** The [section] in force at line `line` (1-based) of a TOML text. */
function sectionAt(text, line) {
  let section = '';
  text.split('\n').slice(0, line).forEach((l) => {
    const m = l.match(/^\s*\[\s*([A-Za-z_.]+)\s*\]/);
    if (m) section = m[1];
  });
  return section;
}

/** The line (1-based) that sets `section.key` in a TOML text, or null. */
function keyLine(text, dotted) {
  const [section, key] = dotted.split('.');
  let current = '';
  const lines = text.split('\n');
  for (let i = 0; i < lines.length; i++) {
    const m = lines[i].match(/^\s*\[\s*([A-Za-z_.]+)\s*\]/);
    if (m) current = m[1];
    else if (current === section && new RegExp(`^\\s*${key}\\s*=`).test(lines[i])) return i + 1;
  }
  return null;
}

// ------------------------------------------------------------ the results

const SHORTCUTS = [
  ['Space', 'play or pause (when no control has focus)'],
  ['?', 'this list of shortcuts'],
  ['Esc', 'close this list'],
  ['← → ↑ ↓', 'pan the view (view focused)'],
  ['+ / −', 'zoom in or out (view focused)'],
  ['F', 'follow the snake again (view focused)'],
  ['0 or Home', 'restore the view: follow, zoom 1 (view focused)'],
  ['Delete', 'remove the selected waypoint (view focused, path following)'],
  ['Backspace', 'remove the last waypoint (view focused, path following)'],
  ['Tab / Shift+Tab', 'move between controls; arrow keys move a slider, Home/End switch tabs'],
];

const STYLE = `
.results { border-top: 1px solid var(--line); padding-top: 8px; margin-top: 10px; }
.results h2 { font-size: 12px; text-transform: uppercase; letter-spacing: 0.8px; color: var(--muted); margin: 0 0 6px; font-weight: 600; }
.results .buttons { display: flex; flex-wrap: wrap; gap: 6px; }
.results .buttons button { flex: 1 1 auto; padding: 7px 10px; min-width: 44px; }
.results h2 .note { text-transform: none; letter-spacing: 0; font-weight: 400; float: right; }
.results .csv-times { display: flex; flex-wrap: wrap; gap: 6px 12px; align-items: center; }
.results .csv-times .ctl { display: flex; flex-wrap: wrap; gap: 6px; align-items: center; margin: 0 0 6px; }
.results .csv-times .ctl .msg { flex-basis: 100%; }
.results .csv-times input { width: 6.5em; min-height: 36px; }
.results #record[aria-pressed="true"] { border-color: #f05b4b; color: #ffb4ab; }
.results .status { font-size: 13px; min-height: 1.3em; overflow-wrap: anywhere; }
.results .status.bad { color: #ffb4ab; }
.results a { overflow-wrap: anywhere; }
.results .period { font-size: 12.5px; }
body.dropping main { outline: 3px dashed #58c4f5; outline-offset: -6px; }
figcaption .data-button { float: right; margin-left: 10px; padding: 0 8px; min-height: 24px; font-size: 12px; }
#shortcuts-dialog { max-width: min(560px, 92vw); background: #111a23; color: #e6edf3; border: 1px solid #3a4653; border-radius: 8px; }
#shortcuts-dialog::backdrop { background: rgba(0, 0, 0, 0.55); }
#shortcuts-dialog table { border-collapse: collapse; width: 100%; }
#shortcuts-dialog th, #shortcuts-dialog td { text-align: left; padding: 5px 8px; border-bottom: 1px solid #243242; vertical-align: top; }
#shortcuts-dialog kbd { font-family: ui-monospace, monospace; background: #1b2733; border: 1px solid #3a4653; border-radius: 4px; padding: 1px 5px; white-space: nowrap; }
@media (max-width: 700px) {
  figcaption .data-button, .results button { min-height: 44px; min-width: 44px; }
  .results .csv-times input { min-height: 44px; }
}
`;

/**
 * Wires the Results section. `hooks`: { app, Simulation, prepare(sim) (the
 * page's settings of a new simulation), syncControls, clearHistory,
 * applyGuidance, syncPlayButton, showError }. Returns { frame() } for
 * the animation loop; restores a link's settings when the URL holds one.
 */
export function initResults(hooks) {
  const { app } = hooks;
  const style = document.createElement('style');
  style.id = 'results-style';
  style.textContent = STYLE;
  document.head.append(style);

  const status = $('results-status');
  const say = (text, bad = false) => {
    status.textContent = text;
    status.classList.toggle('bad', bad);
  };

  // The joint plots beside the velocity plot, and every plot's data.
  const vFig = $('plot-v').closest('figure');
  const plots = new JointPlots(vFig);
  addDataButton(vFig, 'forward velocity', 'forward-velocity.csv', () =>
    columnsCsv(['t', 'v_t_m_per_s', 'mean_v_t_last_period_m_per_s'], [app.hist.t, app.hist.vt, app.hist.mean]),
  download);
  addDataButton($('plot-path').closest('figure'), 'CM path', 'cm-path.csv', () =>
    columnsCsv(['px_m', 'py_m'], [app.trail.x, app.trail.y]),
  download);
  addDataButton($('fig-e'), 'cross-track error', 'cross-track-error.csv', () =>
    columnsCsv(['t', 'e_m'], [app.ehist.t, app.ehist.e]).replace(/,NaN\n/g, ',\n'),
  download);
  addDataButton(plots.angles.fig, 'joint-angle', 'joint-angles.csv', () => plots.csv('phi'), download);
  addDataButton(plots.torques.fig, 'joint-torque', 'joint-torques.csv', () => plots.csv('u'), download);

  // ---------------------------------------------------------- downloads
  $('dl-csv').addEventListener('click', () => {
    const d = app.sim.get('simulation.duration');
    const dt = app.sim.get('simulation.output_interval');
    say(`Running the scenario from t = 0 to ${d} s …`);
    // The run is made in the worker (after the frame it is working on),
    // so the page stays responsive meanwhile.
    const t0 = performance.now();
    app.sim.runCsvAsync().then(
      (bytes) => {
        const ms = performance.now() - t0;
        download('snake-run.csv', bytes, 'text/csv');
        app.lastCsv = bytes;
        say(`snake-run.csv: the run from 0 to ${d} s every ${dt} s (${(bytes.length / 1e6).toFixed(2)} MB, ${ms.toFixed(0)} ms), the CSV of snake-cli run of the scenario TOML.`);
      },
      (e) => say(`No CSV: ${e.message.replace(/^scenario: /, '')}`, true),
    );
  });
  $('dl-toml').addEventListener('click', () => {
    download('scenario.toml', app.sim.scenarioToml(), 'application/toml');
    say('scenario.toml: every setting in force (snake-cli run scenario.toml runs it).');
  });
  $('dl-png').addEventListener('click', () => {
    $('view').toBlob((blob) => {
      if (!blob) {
        say('No PNG: the view could not be captured.', true);
        return;
      }
      download('snake-view.png', blob);
      say('snake-view.png: the view as drawn now.');
    }, 'image/png');
  });

  // ---------------------------------------------------------- loading
  /** Replaces the simulation by `sim` (a scenario just loaded): every
   * control then shows its value, the guidance its kind and path. */
  const adopt = (sim) => {
    hooks.prepare(sim);
    // The new scenario's copy; the worker starts it from rest.
    app.sim.adopt(sim);
    const kind = sim.get('guidance.kind') || 'none';
    const wp = Array.from(sim.waypoints());
    app.path = { x: wp.filter((_, i) => i % 2 === 0), y: wp.filter((_, i) => i % 2 === 1) };
    app.selectedWaypoint = -1;
    app.guideKind = kind;
    $('guide-kind').value = kind;
    hooks.syncControls();
    hooks.applyGuidance();
    hooks.clearHistory();
    hooks.showError(null);
    plots.clear();
    app.playing = true;
    hooks.syncPlayButton();
  };
  /** Loads a TOML scenario; a refused file changes nothing. */
  const loadToml = (text, name) => {
    let sim;
    try {
      sim = hooks.Simulation.fromToml(text, name);
    } catch (e) {
      say(loadErrorWords(e.message, text, name), true);
      return false;
    }
    adopt(sim);
    say(`Loaded ${name}: every control shows its settings; the run starts from rest.`);
    return true;
  };
  app.loadToml = loadToml;
  const file = $('load-file');
  $('load-toml').addEventListener('click', () => file.click());
  file.addEventListener('change', async () => {
    const f = file.files && file.files[0];
    if (f) loadToml(await f.text(), f.name);
    file.value = '';
  });
  const hasFiles = (e) => e.dataTransfer && [...e.dataTransfer.types].includes('Files');
  document.addEventListener('dragover', (e) => {
    if (!hasFiles(e)) return;
    e.preventDefault();
    e.dataTransfer.dropEffect = 'copy';
    document.body.classList.add('dropping');
  });
  document.addEventListener('dragleave', (e) => {
    if (e.relatedTarget === null) document.body.classList.remove('dropping');
  });
  document.addEventListener('drop', async (e) => {
    if (!hasFiles(e)) return;
    e.preventDefault();
    document.body.classList.remove('dropping');
    const f = e.dataTransfer.files[0];
    if (f) loadToml(await f.text(), f.name);
  });

  // ---------------------------------------------------------- the link
  const link = $('share-link');
  const makeLink = async () => {
    const s = await encodeScenario(app.sim.scenarioToml());
    const cam = app.camera;
    const view = [`speed=${app.speed}`, `zoom=${cam.zoom}`];
    if (!cam.follow) view.push(`x=${cam.x}`, `y=${cam.y}`);
    const url = new URL(window.location.href);
    url.hash = `s=${s}&${view.join('&')}`;
    return url.href;
  };
  $('copy-link').addEventListener('click', async () => {
    const href = await makeLink();
    link.href = href;
    link.textContent = 'link to these settings';
    link.hidden = false;
    app.lastLink = href;
    try {
      await navigator.clipboard.writeText(href);
      say(`Link copied (${href.length} characters): it restores every setting and the view.`);
    } catch {
      say(`Link ready below (${href.length} characters): copy it from there.`);
    }
  });
  const restoreLink = async () => {
    const params = new URLSearchParams(window.location.hash.slice(1));
    const s = params.get('s');
    if (!s) return;
    let text;
    try {
      text = await decodeScenario(s);
    } catch {
      say('The link holds no readable scenario: the paper values are in force.', true);
      return;
    }
    if (!loadToml(text, 'the link')) return;
    const speed = Number(params.get('speed'));
    if (params.has('speed') && Number.isFinite(speed)) {
      const field = $('speed-n');
      field.value = String(speed);
      field.dispatchEvent(new Event('change'));
    }
    const zoom = Number(params.get('zoom'));
    if (Number.isFinite(zoom) && zoom > 0) app.camera.zoom = zoom;
    const x = Number(params.get('x'));
    const y = Number(params.get('y'));
    if (params.has('x') && Number.isFinite(x) && Number.isFinite(y)) {
      app.camera.follow = false;
      app.camera.jump(x, y);
    }
    say('Settings restored from the link.');
  };

  // ---------------------------------------------------------- recording
  const rec = { recorder: null, started: 0, chunks: [] };
  const recButton = $('record');
  const mime = ['video/webm;codecs=vp9', 'video/webm;codecs=vp8', 'video/webm'].find(
    (m) => window.MediaRecorder && MediaRecorder.isTypeSupported(m),
  );
  if (!mime || !$('view').captureStream) {
    recButton.disabled = true;
    recButton.title = 'This browser cannot record a canvas (MediaRecorder with WebM)';
  }
  const elapsed = () => {
    const s = Math.floor((performance.now() - rec.started) / 1000);
    return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, '0')}`;
  };
  recButton.addEventListener('click', () => {
    if (rec.recorder) {
      rec.recorder.stop();
      return;
    }
    const stream = $('view').captureStream(30);
    const recorder = new MediaRecorder(stream, { mimeType: mime, videoBitsPerSecond: 4e6 });
    rec.chunks = [];
    recorder.ondataavailable = (e) => {
      if (e.data && e.data.size) rec.chunks.push(e.data);
    };
    recorder.onstop = () => {
      for (const track of stream.getTracks()) track.stop();
      const blob = new Blob(rec.chunks, { type: 'video/webm' });
      app.lastVideo = { bytes: blob.size, seconds: (performance.now() - rec.started) / 1000 };
      rec.recorder = null;
      recButton.textContent = 'Record video';
      recButton.setAttribute('aria-pressed', 'false');
      download('snake-view.webm', blob, 'video/webm');
      say(`snake-view.webm: ${app.lastVideo.seconds.toFixed(1)} s of the view (${(blob.size / 1e6).toFixed(2)} MB).`);
    };
    recorder.start(250);
    rec.recorder = recorder;
    rec.started = performance.now();
    recButton.setAttribute('aria-pressed', 'true');
    recButton.textContent = 'Stop recording 0:00';
    say('Recording the view; press the button again to stop and download it.');
  });

  // ---------------------------------------------------------- shortcuts
  const dialog = $('shortcuts-dialog');
  const body = dialog.querySelector('tbody');
  body.replaceChildren(
    ...SHORTCUTS.map(([keys, what]) => {
      const tr = document.createElement('tr');
      const th = document.createElement('th');
      th.scope = 'row';
      th.innerHTML = keys
        .split(' or ')
        .map((k) => `<kbd>${k}</kbd>`)
        .join(' or ');
      const td = document.createElement('td');
      td.textContent = what;
      tr.append(th, td);
      return tr;
    }),
  );
  const opener = $('shortcuts');
  const openShortcuts = () => {
    if (!dialog.open) dialog.showModal();
  };
  opener.addEventListener('click', openShortcuts);
  $('shortcuts-close').addEventListener('click', () => dialog.close());
  dialog.addEventListener('close', () => opener.focus());
  document.addEventListener('keydown', (e) => {
    if (e.key !== '?' || e.ctrlKey || e.metaKey || e.altKey) return;
    const el = e.target;
    const typing = el && (el.isContentEditable || /^(INPUT|TEXTAREA|SELECT)$/.test(el.tagName));
    if (typing && el.type !== 'range') return;
    e.preventDefault();
    openShortcuts();
  });

  // ---------------------------------------------------------- per frame
  const periodOut = $('results-period');
  let periodText = '';
  /** Per animation frame; `fresh`: the state or the view changed. */
  const frame = (fresh = true) => {
    if (fresh) {
      plots.sample(app.sim);
      plots.draw(app.sim.time());
    }
    if (rec.recorder) recButton.textContent = `Stop recording ${elapsed()}`;
    const m = app.sim.periodMetrics();
    const rms = m && m.crossTrackErrorRms !== null ? ` RMS cross-track error over it: ${(m.crossTrackErrorRms * 100).toFixed(1)} cm.` : '';
    const text = m
      ? `Readouts “last period”: the whole gait period [${m.windowStart.toFixed(2)}, ${m.windowEnd.toFixed(2)}] s, the metrics of snake-cli run over it.${rms}`
      : 'Readouts “last period”: after the first whole gait period.';
    if (text !== periodText) {
      periodText = text;
      periodOut.textContent = text;
    }
  };
  // Settled once a link's settings are in force (at once without a link).
  const restored = restoreLink();
  return { frame, loadToml, plots, restored };
}
