// magcal_log's live view. It draws what the server streams (/events) and shows the
// server's words as they are: every figure and sentence on the page comes from the same
// function as the terminal's status line (status_words.h). What is computed here is
// geometry for drawing only.
'use strict';

const token = document.querySelector('meta[name="magcal-token"]').content;

// ---- State from the stream -----------------------------------------------------------

const live = {
  xyz: new Float32Array(3 * 4096),  // raw samples, device units
  count: 0,
  status: null,  // the latest "status" document (web_json.h)
  grid: null,  // {rows, columns, face_cells}
  cells: 0,
  cellCentres: [],  // unit direction per coverage cell, from the grid's faces
};

function appendSamples(first, values) {
  if (first !== live.count) return;  // out of step (cannot happen on one stream)
  const needed = 3 * live.count + values.length;
  if (needed > live.xyz.length) {
    const grown = new Float32Array(Math.max(needed, 2 * live.xyz.length));
    grown.set(live.xyz.subarray(0, 3 * live.count));
    live.xyz = grown;
  }
  live.xyz.set(values, 3 * live.count);
  live.count += values.length / 3;
}

// Direction at the centre of grid face (row, column): rows of equal angle from +Z
// down, columns from longitude -180 degrees, as the server lays them out.
function faceDirection(row, column, grid) {
  const polar = (row + 0.5) * Math.PI / grid.rows;
  const longitude = -Math.PI + (column + 0.5) * 2 * Math.PI / grid.columns;
  return [Math.sin(polar) * Math.cos(longitude), Math.sin(polar) * Math.sin(longitude),
          Math.cos(polar)];
}

function gridCorner(row, column, grid) {
  const polar = row * Math.PI / grid.rows;
  const longitude = -Math.PI + column * 2 * Math.PI / grid.columns;
  return [Math.sin(polar) * Math.cos(longitude), Math.sin(polar) * Math.sin(longitude),
          Math.cos(polar)];
}

function onHello(hello) {
  live.count = 0;  // a new stream sends every sample again
  live.grid = hello.grid;
  live.cells = hello.cells;
  const sums = Array.from({length: hello.cells}, () => [0, 0, 0]);
  for (let row = 0; row < hello.grid.rows; ++row) {
    for (let column = 0; column < hello.grid.columns; ++column) {
      const cell = hello.grid.face_cells[row * hello.grid.columns + column];
      const d = faceDirection(row, column, hello.grid);
      const area = Math.sin((row + 0.5) * Math.PI / hello.grid.rows);
      for (let k = 0; k < 3; ++k) sums[cell][k] += area * d[k];
    }
  }
  live.cellCentres = sums.map((s) => {
    const n = Math.hypot(s[0], s[1], s[2]) || 1;
    return [s[0] / n, s[1] / n, s[2] / n];
  });
  document.getElementById('save-path').textContent =
      hello.save_path ? 'writes ' + hello.save_path : '';
}

// ---- The words -----------------------------------------------------------------------

const wordIds = ['samples', 'rate', 'lost', 'bad', 'coverage', 'rms', 'heading', 'fit',
                 'motion', 'hint', 'line'];

function showStatus(status) {
  live.status = status;
  for (const id of wordIds) {
    document.getElementById('w-' + id).textContent = status.words[id] || '';
  }
  const clamp = (p) => Math.max(0, Math.min(100, p));
  document.getElementById('coverage-fill').style.width =
      clamp(status.coverage_percent) + '%';
  document.getElementById('coverage-target').style.left =
      clamp(status.coverage_target_percent) + '%';
}

function setState(text, kind) {
  const state = document.getElementById('state');
  state.textContent = text;
  state.className = 'state ' + (kind || '');
}

// ---- Drawing -------------------------------------------------------------------------

// A view that the mouse turns: yaw about the world's Z, then pitch about the screen's X.
class View {
  constructor(canvas, draw) {
    this.canvas = canvas;
    this.draw = draw;
    this.yaw = -0.6;
    this.pitch = -1.1;
    this.zoom = 1;
    let last = null;
    canvas.addEventListener('pointerdown', (e) => {
      last = [e.clientX, e.clientY];
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener('pointermove', (e) => {
      if (last === null) return;
      this.yaw += (e.clientX - last[0]) * 0.01;
      this.pitch = Math.max(-Math.PI, Math.min(0, this.pitch + (e.clientY - last[1]) * 0.01));
      last = [e.clientX, e.clientY];
      requestDraw();
    });
    canvas.addEventListener('pointerup', () => { last = null; });
    canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.zoom = Math.max(0.3, Math.min(5, this.zoom * Math.exp(-e.deltaY * 0.001)));
      requestDraw();
    }, {passive: false});
  }

  // Sizes the canvas to its box; returns its 2-D context with the origin at the centre.
  begin() {
    const ratio = window.devicePixelRatio || 1;
    const width = Math.round(this.canvas.clientWidth * ratio);
    const height = Math.round(this.canvas.clientHeight * ratio);
    if (this.canvas.width !== width || this.canvas.height !== height) {
      this.canvas.width = width;
      this.canvas.height = height;
    }
    const g = this.canvas.getContext('2d');
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.clearRect(0, 0, width, height);
    g.translate(width / 2, height / 2);
    this.half = Math.min(width, height) / 2;
    this.ratio = ratio;
    const cy = Math.cos(this.yaw), sy = Math.sin(this.yaw);
    const cp = Math.cos(this.pitch), sp = Math.sin(this.pitch);
    // Rows of the world-to-view rotation: x right, y up, z towards the viewer.
    this.rows = [[cy, -sy, 0], [cp * sy, cp * cy, -sp], [sp * sy, sp * cy, cp]];
    return g;
  }

  // [screen x, screen y, depth] of world point p about `centre`, `scale` pixels a unit.
  project(p, centre, scale) {
    const d = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
    const r = this.rows;
    const s = scale * this.zoom;
    return [s * (r[0][0] * d[0] + r[0][1] * d[1] + r[0][2] * d[2]),
            -s * (r[1][0] * d[0] + r[1][1] * d[1] + r[1][2] * d[2]),
            r[2][0] * d[0] + r[2][1] * d[1] + r[2][2] * d[2]];
  }
}

function mul(m, v) {
  return [m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]];
}

const kMaxDrawnPoints = 20000;  // more only slows the drawing down

function drawAxes(g, view, centre, length, scale) {
  const names = ['X', 'Y', 'Z'];
  const colours = ['#e5605a', '#4fc3a1', '#5a9be5'];
  const o = view.project(centre, centre, scale);
  g.font = `${12 * view.ratio}px system-ui, sans-serif`;
  for (let k = 0; k < 3; ++k) {
    const tip = centre.slice();
    tip[k] += length;
    const t = view.project(tip, centre, scale);
    g.strokeStyle = colours[k];
    g.lineWidth = view.ratio;
    g.beginPath();
    g.moveTo(o[0], o[1]);
    g.lineTo(t[0], t[1]);
    g.stroke();
    g.fillStyle = colours[k];
    g.fillText(names[k], t[0] + 4, t[1] - 4);
  }
}

function drawRaw(view) {
  const g = view.begin();
  const n = live.count;
  const xyz = live.xyz;
  const fit = live.status && live.status.fit && live.status.fit.ok ? live.status.fit : null;
  let centre = [0, 0, 0];
  let radius = 1;
  if (n > 0) {
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (let i = 0; i < n; ++i) {
      for (let k = 0; k < 3; ++k) {
        lo[k] = Math.min(lo[k], xyz[3 * i + k]);
        hi[k] = Math.max(hi[k], xyz[3 * i + k]);
      }
    }
    centre = fit ? fit.centre : [0, 1, 2].map((k) => (lo[k] + hi[k]) / 2);
    radius = Math.max(...[0, 1, 2].map((k) => Math.max(hi[k] - centre[k], centre[k] - lo[k])));
    radius = radius > 0 ? radius : 1;
  }
  const scale = 0.8 * view.half / radius;
  drawAxes(g, view, centre, 0.6 * radius, scale);
  if (fit) drawEllipsoid(g, view, fit, scale);
  const stride = Math.max(1, Math.ceil(n / kMaxDrawnPoints));
  const size = 2 * view.ratio;
  for (let i = 0; i < n; i += stride) {
    const p = view.project([xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]], centre, scale);
    const light = Math.round(150 + 100 * Math.max(-1, Math.min(1, p[2] / radius)));
    g.fillStyle = `rgb(${light}, ${Math.round(light * 0.75)}, 80)`;
    g.fillRect(p[0] - size / 2, p[1] - size / 2, size, size);
  }
}

// The fitted ellipsoid centre + shape u, as meridians and parallels; the far side dim.
function drawEllipsoid(g, view, fit, scale) {
  const point = (polar, longitude) => {
    const u = [Math.sin(polar) * Math.cos(longitude), Math.sin(polar) * Math.sin(longitude),
               Math.cos(polar)];
    const m = mul(fit.shape, u);
    return view.project([fit.centre[0] + m[0], fit.centre[1] + m[1], fit.centre[2] + m[2]],
                        fit.centre, scale);
  };
  const curve = (at, steps) => {
    let previous = at(0);
    for (let s = 1; s <= steps; ++s) {
      const next = at(s / steps);
      g.strokeStyle = previous[2] + next[2] >= 0 ? 'rgba(120, 200, 255, 0.55)'
                                                 : 'rgba(120, 200, 255, 0.15)';
      g.beginPath();
      g.moveTo(previous[0], previous[1]);
      g.lineTo(next[0], next[1]);
      g.stroke();
      previous = next;
    }
  };
  g.lineWidth = view.ratio;
  for (let j = 0; j < 12; ++j) {
    curve((t) => point(t * Math.PI, j * Math.PI / 6), 36);
  }
  for (let i = 1; i < 8; ++i) {
    curve((t) => point(i * Math.PI / 8, t * 2 * Math.PI), 72);
  }
}

function drawSphere(view) {
  const g = view.begin();
  const scale = 0.8 * view.half;
  const origin = [0, 0, 0];
  const status = live.status;
  const counts = status && status.cell_counts ? status.cell_counts : [];
  const grid = live.grid;
  if (grid) {
    // Faces on the near side only: the sphere is convex, so no sorting is needed.
    let most = 1;
    for (const c of counts) most = Math.max(most, c);
    for (let row = 0; row < grid.rows; ++row) {
      for (let column = 0; column < grid.columns; ++column) {
        const middle = view.project(faceDirection(row, column, grid), origin, scale);
        if (middle[2] <= 0) continue;
        const cell = grid.face_cells[row * grid.columns + column];
        const count = counts.length > cell ? counts[cell] : 0;
        const shade = count > 0 ? 0.25 + 0.6 * Math.log1p(count) / Math.log1p(most) : 0;
        g.fillStyle = count > 0 ? `rgba(79, 195, 161, ${shade})` : 'rgba(229, 96, 90, 0.22)';
        const corners = [[row, column], [row, column + 1], [row + 1, column + 1],
                         [row + 1, column]].map(([r, c]) =>
                             view.project(gridCorner(r, c, grid), origin, scale));
        g.beginPath();
        g.moveTo(corners[0][0], corners[0][1]);
        for (const c of corners.slice(1)) g.lineTo(c[0], c[1]);
        g.closePath();
        g.fill();
      }
    }
    drawCellMarks(g, view, counts, scale);
  }
  const fit = status && status.fit && status.fit.ok ? status.fit : null;
  if (fit) {
    const n = live.count;
    const xyz = live.xyz;
    const stride = Math.max(1, Math.ceil(n / kMaxDrawnPoints));
    const size = 2 * view.ratio;
    g.fillStyle = '#f2d27a';
    for (let i = 0; i < n; i += stride) {
      const u = mul(fit.to_unit, [xyz[3 * i] - fit.centre[0], xyz[3 * i + 1] - fit.centre[1],
                                  xyz[3 * i + 2] - fit.centre[2]]);
      const p = view.project(u, origin, scale);
      if (p[2] < 0) continue;  // behind the sphere
      g.fillRect(p[0] - size / 2, p[1] - size / 2, size, size);
    }
  } else {
    g.fillStyle = '#8d99a8';
    g.font = `${14 * view.ratio}px system-ui, sans-serif`;
    g.textAlign = 'center';
    g.fillText('the calibrated samples appear with the first fit', 0, view.half * 0.92);
  }
  drawAxes(g, view, origin, 1.15, scale);
}

// An x at the centre of each empty cell on the near side.
function drawCellMarks(g, view, counts, scale) {
  if (counts.length === 0) return;
  const arm = 4 * view.ratio;
  g.strokeStyle = 'rgba(229, 96, 90, 0.9)';
  g.lineWidth = 1.5 * view.ratio;
  live.cellCentres.forEach((direction, cell) => {
    if (counts[cell] > 0) return;
    const p = view.project(direction, [0, 0, 0], scale);
    if (p[2] <= 0.15) return;
    g.beginPath();
    g.moveTo(p[0] - arm, p[1] - arm);
    g.lineTo(p[0] + arm, p[1] + arm);
    g.moveTo(p[0] + arm, p[1] - arm);
    g.lineTo(p[0] - arm, p[1] + arm);
    g.stroke();
  });
}

const views = [new View(document.getElementById('raw-view'), drawRaw),
               new View(document.getElementById('sphere-view'), drawSphere)];
let drawPending = false;

function requestDraw() {
  if (drawPending) return;
  drawPending = true;
  requestAnimationFrame(() => {
    drawPending = false;
    for (const view of views) view.draw(view);
  });
}
window.addEventListener('resize', requestDraw);

// ---- The stream and the save button --------------------------------------------------

const events = new EventSource('/events');
events.addEventListener('open', () => setState('live', 'live'));
events.addEventListener('hello', (e) => onHello(JSON.parse(e.data)));
events.addEventListener('samples', (e) => {
  const data = JSON.parse(e.data);
  appendSamples(data.first, data.xyz);
  requestDraw();
});
events.addEventListener('status', (e) => {
  showStatus(JSON.parse(e.data));
  requestDraw();
});
events.addEventListener('end', (e) => {
  events.close();  // no reconnection to a session that is over
  setState(JSON.parse(e.data).message, 'ended');
  document.getElementById('save').disabled = true;
});
events.addEventListener('error', () => {
  if (events.readyState !== EventSource.CLOSED) setState('reconnecting\u2026');
});

document.getElementById('save').addEventListener('click', async () => {
  const button = document.getElementById('save');
  const result = document.getElementById('save-result');
  button.disabled = true;
  result.className = '';
  result.textContent = 'fitting\u2026';
  try {
    const response = await fetch('/api/save', {method: 'POST',
                                                headers: {'X-Magcal-Token': token}});
    // The save's outcome is JSON; a refusal before it (a stale token) is plain text.
    const text = await response.text();
    let message = text.trim();
    try {
      message = JSON.parse(text).message;
    } catch (notJson) {
      // the text as it is
    }
    result.textContent = message;
    result.className = response.ok ? 'ok' : 'error';
  } catch (error) {
    result.textContent = 'save failed: ' + error.message;
    result.className = 'error';
  } finally {
    if (events.readyState !== EventSource.CLOSED) button.disabled = false;
  }
});

requestDraw();
