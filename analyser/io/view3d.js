// The 3-D view of a report: the boundary faces of labelled voxels (aspects, uniqueness domains),
// drawn on a 2-D canvas with back-face culling and the painter's algorithm; drag to rotate,
// wheel to zoom, a layer selector and a legend whose boxes hide or show each label.
// Data: <script type="application/json" id="view3d-data">, see analyser/io/view3d.py.
(function () {
  "use strict";
  var el = document.getElementById("view3d-data");
  var canvas = document.getElementById("view3d-canvas");
  if (!el || !canvas) { return; }
  var data = JSON.parse(el.textContent);
  var ctx = canvas.getContext("2d");

  function bytes(b64) {
    var s = atob(b64), out = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) { out[i] = s.charCodeAt(i); }
    return out;
  }
  function rgb(hex) {
    return [parseInt(hex.substr(1, 2), 16), parseInt(hex.substr(3, 2), 16), parseInt(hex.substr(5, 2), 16)];
  }

  // faces: cell (i, j, k), kind = 2 * axis + (normal along +axis), label index
  var layers = {};
  Object.keys(data.layers).forEach(function (name) {
    var L = data.layers[name], R = L.res;
    var cells = bytes(L.cells), kind = bytes(L.kind);
    var lb = bytes(L.label), label = new Uint16Array(lb.buffer, 0, lb.length / 2);
    var n = kind.length, centre = new Float32Array(3 * n);
    for (var f = 0; f < n; f++) {
      var axis = kind[f] >> 1, plus = kind[f] & 1;
      for (var a = 0; a < 3; a++) {
        var c = cells[3 * f + a] + (a === axis ? plus : 0.5);
        centre[3 * f + a] = 2 * c / R - 1;
      }
    }
    layers[name] = {n: n, res: R, kind: kind, label: label, centre: centre, legend: L.legend,
                    colour: L.legend.map(function (e) { return rgb(e.colour); }),
                    hidden: L.legend.map(function () { return false; })};
  });

  var state = {yaw: -0.7, pitch: 0.45, zoom: 1.0, layer: data.initial};

  function rotate(v, cy, sy, cp, sp) {
    var x1 = v[0] * cy - v[1] * sy, y1 = v[0] * sy + v[1] * cy, z1 = v[2];
    return [x1, z1 * cp + y1 * sp, -y1 * cp + z1 * sp];
  }

  function draw() {
    var L = layers[state.layer];
    var W = canvas.width, H = canvas.height, scale = 0.36 * Math.min(W, H) * state.zoom, D = 5;
    var cy = Math.cos(state.yaw), sy = Math.sin(state.yaw), cp = Math.cos(state.pitch), sp = Math.sin(state.pitch);
    var axes = [[1, 0, 0], [0, 1, 0], [0, 0, 1]].map(function (e) { return rotate(e, cy, sy, cp, sp); });
    var half = [1 / L.res, 1 / L.res, 1 / L.res];
    var light = [0.3, 0.55, 0.78];
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, W, H);
    // visible faces: the rotated normal points to the viewer (+z)
    var visibleKind = [], shade = [];
    for (var k = 0; k < 6; k++) {
      var sgn = (k & 1) ? 1 : -1, ax = axes[k >> 1];
      var nz = sgn * ax[2];
      visibleKind.push(nz > 1e-9);
      shade.push(0.38 + 0.62 * Math.max(0, sgn * (ax[0] * light[0] + ax[1] * light[1] + ax[2] * light[2])));
    }
    var idx = [], depth = new Float32Array(L.n), proj = new Float32Array(3 * L.n);
    for (var f = 0; f < L.n; f++) {
      if (!visibleKind[L.kind[f]] || L.hidden[L.label[f]]) { continue; }
      var p = rotate([L.centre[3 * f], L.centre[3 * f + 1], L.centre[3 * f + 2]], cy, sy, cp, sp);
      proj[3 * f] = p[0]; proj[3 * f + 1] = p[1]; proj[3 * f + 2] = p[2];
      depth[f] = p[2];
      idx.push(f);
    }
    idx.sort(function (a, b) { return depth[a] - depth[b]; });
    var cx = W / 2, cyy = H / 2;
    function screen(x, y, z) { var s = scale * D / (D - z); return [cx + x * s, cyy - y * s]; }
    for (var q = 0; q < idx.length; q++) {
      var g = idx[q], axis = L.kind[g] >> 1;
      var u = axes[(axis + 1) % 3], v = axes[(axis + 2) % 3];
      var hu = half[(axis + 1) % 3], hv = half[(axis + 2) % 3];
      var x = proj[3 * g], y = proj[3 * g + 1], z = proj[3 * g + 2];
      var c = L.colour[L.label[g]], s = shade[L.kind[g]];
      ctx.fillStyle = "rgb(" + (c[0] * s | 0) + "," + (c[1] * s | 0) + "," + (c[2] * s | 0) + ")";
      ctx.beginPath();
      var corners = [[-1, -1], [1, -1], [1, 1], [-1, 1]];
      for (var m = 0; m < 4; m++) {
        var a = corners[m][0] * hu, b = corners[m][1] * hv;
        var P = screen(x + a * u[0] + b * v[0], y + a * u[1] + b * v[1], z + a * u[2] + b * v[2]);
        if (m === 0) { ctx.moveTo(P[0], P[1]); } else { ctx.lineTo(P[0], P[1]); }
      }
      ctx.closePath();
      ctx.fill();
      ctx.strokeStyle = ctx.fillStyle;
      ctx.lineWidth = 0.6;
      ctx.stroke();
    }
    // the box and the names of its axes
    ctx.strokeStyle = "#9098a8";
    ctx.lineWidth = 1;
    var corners3 = [];
    for (var i = 0; i < 8; i++) {
      var pt = rotate([(i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1], cy, sy, cp, sp);
      corners3.push(screen(pt[0], pt[1], pt[2]));
    }
    [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]].forEach(function (e) {
      ctx.beginPath(); ctx.moveTo(corners3[e[0]][0], corners3[e[0]][1]);
      ctx.lineTo(corners3[e[1]][0], corners3[e[1]][1]); ctx.stroke();
    });
    ctx.fillStyle = "#1d2330";
    ctx.font = "13px sans-serif";
    [[1.15, -1, -1], [-1, 1.15, -1], [-1, -1, 1.15]].forEach(function (e, a) {
      var pt = rotate(e, cy, sy, cp, sp), P = screen(pt[0], pt[1], pt[2]);
      ctx.fillText(data.axes[a] + " " + data.bounds[a][0].toPrecision(3) + ".." + data.bounds[a][1].toPrecision(3),
                   P[0], P[1]);
    });
    canvas.dataset.drawn = String(idx.length);
  }

  var pending = false;
  function redraw() {
    if (pending) { return; }
    pending = true;
    window.requestAnimationFrame(function () { pending = false; draw(); });
  }

  function legend() {
    var box = document.getElementById("view3d-legend");
    var L = layers[state.layer];
    box.innerHTML = "";
    L.legend.forEach(function (e, i) {
      var lab = document.createElement("label");
      var cb = document.createElement("input");
      cb.type = "checkbox"; cb.checked = !L.hidden[i];
      cb.addEventListener("change", function () { L.hidden[i] = !cb.checked; redraw(); });
      var sw = document.createElement("span");
      sw.className = "swatch"; sw.style.background = e.colour;
      lab.appendChild(cb); lab.appendChild(sw); lab.appendChild(document.createTextNode(e.name));
      box.appendChild(lab);
    });
  }

  var select = document.getElementById("view3d-layer");
  Object.keys(layers).forEach(function (name) {
    var o = document.createElement("option");
    o.value = name; o.textContent = data.layers[name].title; o.selected = name === state.layer;
    select.appendChild(o);
  });
  select.addEventListener("change", function () { state.layer = select.value; legend(); redraw(); });

  var drag = null;
  canvas.addEventListener("pointerdown", function (e) {
    drag = [e.clientX, e.clientY];
    try { canvas.setPointerCapture(e.pointerId); } catch (err) { /* a synthetic event has no pointer */ }
  });
  canvas.addEventListener("pointerup", function () { drag = null; });
  canvas.addEventListener("pointermove", function (e) {
    if (!drag) { return; }
    state.yaw += (e.clientX - drag[0]) * 0.01;
    state.pitch = Math.max(-1.55, Math.min(1.55, state.pitch + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY];
    redraw();
  });
  canvas.addEventListener("wheel", function (e) {
    e.preventDefault();
    state.zoom = Math.max(0.3, Math.min(6, state.zoom * Math.exp(-e.deltaY * 0.001)));
    redraw();
  }, {passive: false});

  legend();
  draw();
  document.body.dataset.view3d = "ready";
})();
