/* iadsim interactive stability maps (iadsim/explorer).  Needs Plotly (embedded before it).
 *
 * Every <div class="explorer" data-payload="KEY" data-colour="..."> draws the map of the
 * payload in <script type="application/json" id="iadsim-payload-KEY">: hover a cell for its
 * values, click it for its decimated alpha(t) and Delta theta(t), switch the colour field,
 * toggle the B = 0 line; Plotly zooms (drag) and pans (shift-drag or the pan tool).
 * window.iadsimExplorers[id] exposes each explorer; document.body.dataset.explorers is
 * "ready" once every explorer is drawn (or "error: ..." when one failed).
 */
(function () {
  "use strict";

  const config = JSON.parse(document.getElementById("iadsim-explorer-config").textContent);
  const payloads = {};
  window.iadsimExplorers = {};

  function expand(p) {
    // text fields come as {categories, codes}, the axes as {axis}; the fitted B of
    // accepted fits is derived
    const fields = p.fields, nx = p.x.values.length, n = nx * p.y.values.length;
    for (const name of Object.keys(fields)) {
      const f = fields[name];
      if (f && f.categories) fields[name] = f.codes.map(function (c) { return f.categories[c]; });
      if (f && f.axis) {
        const values = [];
        for (let cell = 0; cell < n; cell++) {
          values.push(f.axis === "x" ? p.x.values[cell % nx] : p.y.values[Math.floor(cell / nx)]);
        }
        fields[name] = values;
      }
    }
    if (fields.b_long_per_s) {
      fields.b_fit_accepted = fields.b_long_per_s.map(function (b, i) {
        return !fields.fit_accepted || fields.fit_accepted[i] === "yes" ? b : null;
      });
    }
    return fields;
  }

  function payload(key) {
    if (!(key in payloads)) {
      const node = document.getElementById("iadsim-payload-" + key);
      const data = JSON.parse(node.textContent);
      data.fields = expand(data);
      payloads[key] = { data: data, histories: null };
    }
    return payloads[key];
  }

  async function inflate(text) {
    const binary = atob(text);
    const bytes = new Uint8Array(binary.length);
    for (let i = 0; i < binary.length; i++) bytes[i] = binary.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
    return new Response(stream).arrayBuffer();
  }

  async function histories(entry) {
    const packed = entry.data.history;
    if (!packed) return null;
    if (!entry.histories) {
      entry.histories = inflate(packed.data).then(function (buffer) {
        const offsets = [0];
        for (const c of packed.count) offsets.push(offsets[offsets.length - 1] + c);
        return { view: new DataView(buffer), offsets: offsets, total: offsets[offsets.length - 1] };
      });
    }
    return entry.histories;
  }

  async function series(entry, cell) {
    const decoded = await histories(entry);
    if (!decoded) return null;
    const packed = entry.data.history;
    const start = decoded.offsets[cell], count = packed.count[cell], n = decoded.total;
    const t = [], alpha = [], delta = [];
    const sa = packed.scale_alpha[cell] || 0, sd = packed.scale_delta[cell] || 0;
    let ticks = 0;
    for (let k = start; k < start + count; k++) {
      ticks += decoded.view.getUint16(2 * k, true);
      t.push(ticks / 65535 * packed.t_max);
      alpha.push(decoded.view.getInt16(2 * (n + k), true) * sa);
      delta.push(decoded.view.getInt16(2 * (2 * n + k), true) * sd);
    }
    return { t: t, alpha: alpha, delta: delta };
  }

  function format(value, fmt) {
    if (value === null || value === undefined) return "n/a";
    if (!fmt) return String(value);
    if (fmt.endsWith("f")) return value.toFixed(parseInt(fmt.slice(1), 10));
    return Number(value.toPrecision(parseInt(fmt.slice(1), 10))).toString();
  }

  function regimeOf(fields, cell) {
    if (fields.status && fields.status[cell] !== "success") return "failed";
    const regime = fields.regime ? fields.regime[cell] : "";
    return regime || "unclassified";
  }

  function grid(p, values) {
    const nx = p.x.values.length, ny = p.y.values.length, out = [];
    for (let i = 0; i < ny; i++) out.push(values.slice(i * nx, (i + 1) * nx));
    return out;
  }

  function ticks(axis) {
    if (axis.text) return { tickvals: axis.position, ticktext: axis.values };
    if (!axis.log) return {};
    const lo = Math.ceil(Math.min.apply(null, axis.position) - 1e-9);
    const hi = Math.floor(Math.max.apply(null, axis.position) + 1e-9);
    const vals = [], text = [];
    for (let k = lo; k <= hi; k++) { vals.push(k); text.push(String(Number((10 ** k).toPrecision(1)))); }
    return { tickvals: vals, ticktext: text };
  }

  function tooltips(p) {
    const n = p.x.values.length * p.y.values.length, out = [];
    for (let cell = 0; cell < n; cell++) {
      out.push(p.tooltip.map(function (row) {
        const values = p.fields[row[1]];
        return row[0] + ": " + format(values[cell], row[2]);
      }).join("<br>"));
    }
    return grid(p, out);
  }

  function mapTraces(ex) {
    const p = ex.payload, key = ex.colour;
    const field = p.colours[key][1];
    const n = p.x.values.length * p.y.values.length;
    let z, extra = {};
    if (key === "regime") {
      const names = config.regimes.map(function (r) { return r[0]; });
      const values = [];
      for (let cell = 0; cell < n; cell++) values.push(names.indexOf(regimeOf(p.fields, cell)));
      z = grid(p, values);
      const scale = [];
      config.regimes.forEach(function (r, k) {
        scale.push([k / names.length, r[2]], [(k + 1) / names.length, r[2]]);
      });
      extra = { colorscale: scale, zmin: -0.5, zmax: names.length - 0.5,
                colorbar: { tickvals: names.map(function (_, k) { return k; }),
                            ticktext: config.regimes.map(function (r) { return r[1]; }) } };
    } else {
      z = grid(p, p.fields[field]);
      extra = { colorscale: "RdBu", zmid: 0,
                colorbar: { title: { text: "B [1/s]", side: "right" } } };
    }
    // A grey layer under the colours carries the tooltips, so masked (NaN) cells, a
    // rejected fit or a failed run, still show their values and can be clicked.
    const zeros = grid(p, new Array(n).fill(0));
    const traces = [{
      type: "heatmap", x: p.x.position, y: p.y.position, z: zeros, text: ex.text,
      hovertemplate: "%{text}<extra></extra>", name: "cells", showscale: false,
      colorscale: [[0, config.masked], [1, config.masked]],
    }, Object.assign({
      type: "heatmap", x: p.x.position, y: p.y.position, z: z, hoverinfo: "skip",
      name: p.colours[key][0],
    }, extra)];
    if (ex.zeroLine) {
      const bField = key === "b_linear" ? "linear_decay_per_s" :
        (p.fields.b_fit_accepted ? "b_fit_accepted" : "linear_decay_per_s");
      if (p.fields[bField] && p.y.values.length > 1 && p.x.values.length > 1) {
        traces.push({ type: "contour", x: p.x.position, y: p.y.position,
                      z: grid(p, p.fields[bField]), name: "B = 0",
                      contours: { start: 0, end: 0, size: 1, coloring: "none" },
                      line: { color: "black", width: 2 }, showscale: false,
                      hoverinfo: "skip", connectgaps: false });
      }
    }
    return traces;
  }

  function mapLayout(ex) {
    const p = ex.payload;
    ex.root.querySelector(".ex-title").textContent = ex.title + " — " + p.colours[ex.colour][0];
    return {
      margin: { l: 70, r: 20, t: 30, b: 55 }, dragmode: "zoom", hovermode: "closest",
      xaxis: Object.assign({ title: { text: p.x.label } }, ticks(p.x)),
      yaxis: Object.assign({ title: { text: p.y.label } }, ticks(p.y)),
    };
  }

  function emptySeries(ex, message) {
    return Plotly.react(ex.seriesDiv, [], {
      margin: { l: 60, r: 15, t: 40, b: 50 }, xaxis: { visible: false }, yaxis: { visible: false },
      annotations: [{ text: message, showarrow: false, xref: "paper", yref: "paper", x: 0.5, y: 0.5 }],
    }, { displaylogo: false, responsive: true });
  }

  async function select(ex, row, column) {
    const p = ex.payload, cell = row * p.x.values.length + column;
    const data = await series(ex.entry, cell);
    const where = p.x.name + " = " + p.x.values[column] +
      (p.y.name ? ", " + p.y.name + " = " + p.y.values[row] : "");
    ex.selected = { row: row, column: column, cell: cell };
    if (!data || data.t.length === 0) {
      return emptySeries(ex, data ? "no history for " + where : "no history stored with this sweep");
    }
    await Plotly.react(ex.seriesDiv, [
      { x: data.t, y: data.alpha, mode: "lines+markers", marker: { size: 3 }, name: "alpha",
        line: { simplify: false }, xaxis: "x", yaxis: "y" },
      { x: data.t, y: data.delta, mode: "lines+markers", marker: { size: 3 },
        line: { simplify: false }, name: "Delta theta", xaxis: "x", yaxis: "y2" },
    ], {
      title: { text: where + " (" + regimeOf(p.fields, cell) + ")", font: { size: 12 } },
      margin: { l: 60, r: 15, t: 40, b: 50 }, showlegend: false,
      grid: { rows: 2, columns: 1, shared: true },
      xaxis: { title: { text: "time [s]" }, anchor: "y2" },
      yaxis: { title: { text: "alpha [deg]" }, domain: [0.55, 1] },
      yaxis2: { title: { text: "Delta theta [deg]" }, domain: [0, 0.45] },
    }, { displaylogo: false, responsive: true });
    ex.root.dataset.selected = row + "," + column;
    return data;
  }

  function redraw(ex) {
    return Plotly.react(ex.mapDiv, mapTraces(ex), mapLayout(ex),
                        { displaylogo: false, responsive: true, scrollZoom: true });
  }

  async function setup(root) {
    const entry = payload(root.dataset.payload);
    const p = entry.data;
    const ex = {
      root: root, entry: entry, payload: p, text: tooltips(p), title: root.dataset.title || p.title,
      colour: p.colours[root.dataset.colour] ? root.dataset.colour : Object.keys(p.colours)[0],
      zeroLine: true, mapDiv: root.querySelector(".ex-map"),
      seriesDiv: root.querySelector(".ex-series"),
    };
    const choose = root.querySelector("select.ex-colour");
    for (const key of Object.keys(p.colours)) {
      const option = document.createElement("option");
      option.value = key;
      option.textContent = p.colours[key][0];
      option.selected = key === ex.colour;
      choose.appendChild(option);
    }
    choose.addEventListener("change", function () { ex.colour = choose.value; redraw(ex); });
    const zero = root.querySelector("input.ex-zero");
    zero.addEventListener("change", function () { ex.zeroLine = zero.checked; redraw(ex); });
    await redraw(ex);
    await emptySeries(ex, p.history ? "click a cell for alpha(t) and Delta theta(t)"
                                    : "no history stored with this sweep");
    ex.mapDiv.on("plotly_click", function (event) {
      const point = event.points.find(function (pt) { return pt.curveNumber === 0; });
      if (point) select(ex, point.pointNumber[0], point.pointNumber[1]);
    });
    ex.select = function (row, column) { return select(ex, row, column); };
    ex.cellCentre = function (row, column) {
      const layout = ex.mapDiv._fullLayout, box = ex.mapDiv.getBoundingClientRect();
      return { x: box.left + layout.xaxis._offset + layout.xaxis.l2p(p.x.position[column]),
               y: box.top + layout.yaxis._offset + layout.yaxis.l2p(p.y.position[row]) };
    };
    window.iadsimExplorers[root.id] = ex;
  }

  function start() {
    const roots = Array.from(document.querySelectorAll("div.explorer"));
    Promise.all(roots.map(setup)).then(function () {
      document.body.dataset.explorers = "ready";
    }, function (error) {
      document.body.dataset.explorers = "error: " + error;
      console.error(error);
    });
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();
