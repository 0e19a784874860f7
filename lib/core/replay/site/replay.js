// The replay page of `tsrl replay` (docs/replay.md). Everything it draws was precomputed per
// micro step into window.TSRL_REPLAY (replay-data.js, docs/replay.md section 3): a frame only
// indexes those arrays and moves markers.
(function () {
  "use strict";

  const D = window.TSRL_REPLAY;
  if (typeof L === "undefined") throw new Error("leaflet/leaflet.js did not load");
  if (!D) throw new Error("replay-data.js did not load");

  // Okabe-Ito colours, in the order of D.statuses (docs/model.md section 3).
  const STATUS_COLOURS = {
    IDLE: "#bbbbbb",
    ASSIGNED: "#0072b2",
    DELIVERING: "#e69f00",
    RETURNING: "#009e73",
    CHARGING: "#f0e442",
    LOW_BATTERY_RETURN: "#d55e00",
  };
  const TRACK_STEPS = 6;  // the track shows where a UAV was at the last six step ends
  const LOW_BATTERY = 0.3;

  const $ = (id) => document.getElementById(id);
  // Every string from the data (order ids, dates, folder and city names) reaches the page as
  // text, never as markup (docs/replay.md section 2): elements are built here and strings are
  // appended as text nodes. Leaflet's attribution is the one HTML string the page hands on.
  const h = (tag, attributes, ...children) => {
    const e = document.createElement(tag);
    for (const [name, value] of Object.entries(attributes || {})) e.setAttribute(name, value);
    e.append(...children.map((c) => (c instanceof Node ? c : String(c))));
    return e;
  };
  const escapeHtml = (text) =>
    String(text).replace(/[&<>"']/g, (c) => "&#" + c.charCodeAt(0) + ";");
  const body = document.body;
  const state = { m: 0, d: 0, step: 0, pos: 0, uav: -1, playing: false };
  let ep = null;  // the episode shown
  let uavs = [];  // per UAV: {marker, el, dot, bar, track, status}
  let tasks = [];  // per task: {el, task, state, line}
  let deliveries = [];  // per delivery: element
  let deliveriesShown = 0;

  // --- map, city box, depot, basemap -----------------------------------------------------------

  const lngOf = (offset) => (D.origin_e6[0] + offset) / 1e6;
  const latOf = (offset) => (D.origin_e6[1] + offset) / 1e6;
  const box = D.city.box;  // lng_min, lat_min, lng_max, lat_max
  const cityBounds = L.latLngBounds([box[1], box[0]], [box[3], box[2]]);
  const map = L.map("map", { zoomSnap: 0.25 });
  map.fitBounds(cityBounds.pad(0.05));
  L.rectangle(cityBounds, {
    color: "#333", weight: 1.5, dashArray: "6 4", fill: false, interactive: false,
  }).addTo(map);
  const depot = L.marker([D.depot[1], D.depot[0]], {
    icon: L.divIcon({ className: "depot-marker", html: "<span>D</span><b></b>",
                      iconSize: [18, 18] }),
    zIndexOffset: 1000, keyboard: false,
  }).bindTooltip("depot").addTo(map);
  const landedBadge = depot.getElement().querySelector("b");

  const gridLayer = L.layerGroup();
  const trackLayer = L.layerGroup().addTo(map);
  const assignmentLayer = L.layerGroup().addTo(map);
  const deliveryLayer = L.layerGroup().addTo(map);
  const taskLayer = L.layerGroup().addTo(map);
  const uavLayer = L.layerGroup().addTo(map);

  function gridStep(span) {
    for (const s of [1e-3, 2e-3, 5e-3, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5])
      if (span / s <= 10) return s;
    return 10;
  }

  // Lines every `step` degrees over the view, labelled at its left and bottom edges.
  function drawGrid() {
    gridLayer.clearLayers();
    const b = map.getBounds();
    const step = gridStep(Math.max(b.getEast() - b.getWest(), b.getNorth() - b.getSouth()));
    const digits = Math.max(0, Math.ceil(-Math.log10(step) - 1e-9));
    const line = { color: "#c8c8c0", weight: 1, interactive: false };
    const label = (lat, lng, text, anchor) =>
      L.marker([lat, lng], {
        icon: L.divIcon({ className: "grid-label", html: h("span", null, text), iconSize: null,
                          iconAnchor: anchor }),
        interactive: false, keyboard: false,
      }).addTo(gridLayer);
    for (let k = Math.ceil(b.getWest() / step); k * step <= b.getEast(); ++k) {
      const lng = k * step;
      L.polyline([[b.getSouth(), lng], [b.getNorth(), lng]], line).addTo(gridLayer);
      label(b.getSouth(), lng, lng.toFixed(digits) + "\u00b0E", [-2, 16]);
    }
    for (let k = Math.ceil(b.getSouth() / step); k * step <= b.getNorth(); ++k) {
      const lat = k * step;
      L.polyline([[lat, b.getWest()], [lat, b.getEast()]], line).addTo(gridLayer);
      label(lat, b.getWest(), lat.toFixed(digits) + "\u00b0N", [-4, 14]);
    }
  }

  function useGrid() {
    if (body.dataset.basemap === "grid") return;
    body.dataset.basemap = "grid";
    gridLayer.addTo(map);
    drawGrid();
    map.on("moveend", drawGrid);
  }

  // Tiles when they load; the grid as soon as one fails before any has loaded (offline).
  function startBasemap() {
    if (!D.tiles) return useGrid();
    const osm = D.tiles.indexOf("openstreetmap.org") >= 0;
    const tiles = L.tileLayer(D.tiles, {
      maxZoom: 19,
      attribution: osm ? '&copy; <a href="https://www.openstreetmap.org/copyright">' +
                         "OpenStreetMap</a> contributors" : "map tiles: " + escapeHtml(D.tiles),
    });
    let loaded = false;
    tiles.on("tileload", () => {
      loaded = true;
      body.dataset.basemap = "tiles";
    });
    tiles.on("tileerror", () => {
      if (loaded) return;
      map.removeLayer(tiles);
      useGrid();
    });
    tiles.addTo(map);
  }

  // --- one episode -------------------------------------------------------------------------------

  function episodeOf(m, d) {
    return D.methods[m].episodes[d];
  }

  function buildUav(i) {
    const marker = L.marker(cityBounds.getCenter(), {
      icon: L.divIcon({
        className: "uav-marker",
        html: '<span class="dot"></span><span class="num">' + i + "</span>" +
              '<span class="bat"><span></span></span>',
        iconSize: [20, 24], iconAnchor: [10, 10],
      }),
      keyboard: false, riseOnHover: true,
    }).addTo(uavLayer);
    marker.on("click", () => select(i));
    const el = marker.getElement();
    el.dataset.uav = i;
    const track = L.polyline([], { weight: 2.5, opacity: 0.75, interactive: false });
    track.addTo(trackLayer);
    return { marker, el, dot: el.querySelector(".dot"), bar: el.querySelector(".bat span"),
             track, status: -1 };
  }

  function buildTask(task) {
    const marker = L.marker([latOf(task.lat), lngOf(task.lng)], {
      icon: L.divIcon({ className: "task-marker", html: "<span></span>", iconSize: [12, 12] }),
      keyboard: false, zIndexOffset: -500,
    }).addTo(taskLayer);
    const el = marker.getElement();
    el.dataset.task = task.id;
    el.dataset.state = "hidden";
    // From the UAV a task is assigned to, to the task: the dispatcher's decision at a glance.
    const line = L.polyline([], { color: "#0072b2", weight: 1.5, dashArray: "4 4",
                                  interactive: false }).addTo(assignmentLayer);
    return { el, task, state: "", uav: -1, line };
  }

  function buildDelivery(k) {
    const dv = ep.deliveries;
    const marker = L.marker([latOf(dv.lat[k]), lngOf(dv.lng[k])], {
      icon: L.divIcon({ className: "delivery-marker", iconSize: [8, 8] }),
      keyboard: false, zIndexOffset: -800,
    }).addTo(deliveryLayer);
    const el = marker.getElement();
    el.title = "order " + ep.orders[dv.order[k]] + " delivered by UAV " + dv.uav[k];
    el.dataset.shown = "0";
    return el;
  }

  function loadEpisode() {
    for (const layer of [uavLayer, trackLayer, assignmentLayer, taskLayer, deliveryLayer])
      layer.clearLayers();
    ep = episodeOf(state.m, state.d);
    uavs = [];
    for (let i = 0; i < ep.uavs; ++i) uavs.push(buildUav(i));
    tasks = ep.tasks.map(buildTask);
    deliveries = ep.deliveries.step.map((_, k) => buildDelivery(k));
    deliveriesShown = 0;
    if (state.uav >= ep.uavs) state.uav = -1;
    $("slider").max = ep.t_min.length - 1;
    state.step = Math.min(state.step, ep.t_min.length - 1);
    state.pos = state.step;
  }

  // --- drawing one frame -------------------------------------------------------------------------

  const clockText = (t) => {
    const min = Math.round(t);
    return String(Math.floor(min / 60)).padStart(2, "0") + ":" + String(min % 60).padStart(2, "0");
  };

  function taskStateAt(task, s) {
    let found = null;
    for (const c of task.changes) {
      if (c[0] > s) break;
      found = c;
    }
    return found;
  }

  // `pos` is a step, fractional while playing: positions move linearly from one step end to the
  // next; everything else shows step floor(pos).
  function drawUavs(s, frac) {
    const n = ep.uavs, next = Math.min(s + 1, ep.t_min.length - 1);
    const capacity = D.methods[state.m].battery_kj;
    for (let i = 0; i < n; ++i) {
      const u = uavs[i], k = s * n + i, k2 = next * n + i;
      const lng = lngOf(ep.lng[k] + frac * (ep.lng[k2] - ep.lng[k]));
      const lat = latOf(ep.lat[k] + frac * (ep.lat[k2] - ep.lat[k]));
      u.marker.setLatLng([lat, lng]);
      u.el.classList.toggle("at-depot", ep.lng[k] === 0 && ep.lat[k] === 0);
      u.el.dataset.lng = lng.toFixed(6);
      u.el.dataset.lat = lat.toFixed(6);
      const status = ep.status[k];
      if (status !== u.status) {
        u.status = status;
        const name = D.statuses[status];
        u.el.dataset.status = name;
        u.dot.style.background = STATUS_COLOURS[name];
        u.track.setStyle({ color: STATUS_COLOURS[name] });
      }
      const charge = capacity > 0 ? ep.battery_dkj[k] / 10 / capacity : 0;
      u.bar.style.width = Math.round(100 * Math.min(1, charge)) + "%";
      u.el.classList.toggle("low", charge < LOW_BATTERY);
      u.el.classList.toggle("selected", i === state.uav);
      const points = [];
      for (let t = Math.max(0, s - TRACK_STEPS + 1); t <= s; ++t)
        points.push([latOf(ep.lat[t * n + i]), lngOf(ep.lng[t * n + i])]);
      if (frac > 0) points.push([lat, lng]);
      u.track.setLatLngs(points);
    }
  }

  function drawTasks(s) {
    for (const t of tasks) {
      const c = taskStateAt(t.task, s);
      const name = c ? D.task_states[c[1]] : "hidden";
      const uav = c ? c[2] : -1;
      if (name === t.state && uav === t.uav) continue;
      t.state = name;
      t.uav = uav;
      t.el.dataset.state = name;
      t.el.dataset.uav = uav;
      t.el.title = "task " + t.task.id + ": " + name + (uav >= 0 ? " (UAV " + uav + ")" : "");
    }
  }

  // Every frame, since the UAVs move while playing.
  function drawAssignments() {
    for (const t of tasks) {
      const on = t.state === "assigned" && t.uav >= 0 && t.uav < uavs.length;
      if (on) {
        const task = [latOf(t.task.lat), lngOf(t.task.lng)];
        t.line.setLatLngs([uavs[t.uav].marker.getLatLng(), task]);
      } else if (t.line.getLatLngs().length) t.line.setLatLngs([]);
    }
  }

  function drawDeliveries(s) {
    const shown = ep.deliveries.by_step[s];
    for (let k = Math.min(shown, deliveriesShown); k < Math.max(shown, deliveriesShown); ++k)
      deliveries[k].dataset.shown = k < shown ? "1" : "0";
    deliveriesShown = shown;
  }

  function drawWind(s) {
    const u = ep.wind_cms[2 * s] / 100, v = ep.wind_cms[2 * s + 1] / 100;
    const toward = (Math.atan2(u, v) * 180 / Math.PI + 360) % 360;  // clockwise from north
    $("wind-needle").setAttribute("transform", "rotate(" + toward.toFixed(1) + ")");
    $("wind-text").replaceChildren(Math.hypot(u, v).toFixed(1) + " m/s", h("br"), "toward " +
                                   toward.toFixed(0) + "\u00b0 (u " + u.toFixed(1) + ", v " +
                                   v.toFixed(1) + ")");
  }

  function row(swatch, name, count) {
    return h("tr", null, h("td", null, swatch), h("td", null, name),
             h("td", { class: "n" }, count));
  }

  function drawCounts(s) {
    const n = ep.uavs, counts = D.statuses.map(() => 0);
    let landed = 0;
    for (let i = 0; i < n; ++i) {
      ++counts[ep.status[s * n + i]];
      landed += ep.lng[s * n + i] === 0 && ep.lat[s * n + i] === 0;
    }
    landedBadge.textContent = landed > 0 ? landed : "";
    landedBadge.title = landed + " UAVs at the depot";
    $("uav-counts").replaceChildren(...D.statuses.map((name, c) => {
      const swatch = h("span", { class: "swatch" });
      swatch.style.background = STATUS_COLOURS[name];
      return row(swatch, name.toLowerCase().replace(/_/g, " "), counts[c]);
    }));
    const states = {};
    for (const t of tasks) states[t.state] = (states[t.state] || 0) + 1;
    const taskRows = D.task_states.map((name) =>
      row(h("span", { class: "task-marker", "data-state": name }, h("span")), "task " + name,
          states[name] || 0));
    taskRows.push(row(h("span", { class: "delivery-marker" }), "orders delivered",
                      ep.deliveries.by_step[s]));
    $("task-counts").replaceChildren(...taskRows);
  }

  function drawSelected(s) {
    const box = $("uav-info");
    box.dataset.uav = state.uav;
    if (state.uav < 0) {
      box.textContent = "Click a UAV on the map.";
      return;
    }
    const i = state.uav, k = s * ep.uavs + i;
    const status = D.statuses[ep.status[k]];
    const capacity = D.methods[state.m].battery_kj;
    const kj = ep.battery_dkj[k] / 10;
    const speed = (mpm) => mpm + " m/min (" + (mpm * 0.06).toFixed(1) + " km/h)";
    const order = ep.order[k] >= 0 ? ep.orders[ep.order[k]] : "none";
    box.dataset.status = status;
    box.dataset.order = order;
    box.replaceChildren(
      h("b", null, "UAV " + i), ": " + status, h("br"), "battery " + kj.toFixed(1) + " kJ" +
      (capacity > 0 ? " (" + Math.round(100 * kj / capacity) + " %)" : ""), h("br"),
      "airspeed " + speed(ep.airspeed_mpm[k]), h("br"),
      "ground speed " + speed(ep.groundspeed_mpm[k]), h("br"), "carrying order " + order,
      h("br"), "at " + lngOf(ep.lng[k]).toFixed(6) + ", " + latOf(ep.lat[k]).toFixed(6));
  }

  function draw() {
    const s = Math.floor(state.pos), frac = state.playing ? state.pos - s : 0;
    drawUavs(s, frac);
    if (state.playing) drawAssignments();
    if (s === state.drawnStep && state.drawnEpisode === ep) return;
    state.drawnStep = s;
    state.drawnEpisode = ep;
    state.step = s;
    drawTasks(s);
    drawAssignments();
    drawDeliveries(s);
    drawWind(s);
    drawCounts(s);
    drawSelected(s);
    const day = D.days[state.d];
    $("slider").value = s;
    $("clock").textContent = day.date + " " + clockText(ep.t_min[s]) + "  step " + s + "/" +
                             (ep.t_min.length - 1);
    body.dataset.step = s;
    body.dataset.tMin = ep.t_min[s];
    if (!state.playing) writeHash();  // not per frame: browsers throttle history changes
  }

  // --- the URL fragment: method, day, step, uav ------------------------------------------------

  function readHash() {
    const params = new URLSearchParams(location.hash.slice(1));
    const notes = [];
    const m = D.methods.findIndex((x) => x.name === params.get("method"));
    if (params.has("method") && m < 0) notes.push("no method " + params.get("method"));
    if (m >= 0) state.m = m;
    if (params.has("day")) {
      const d = Number(params.get("day"));
      if (Number.isInteger(d) && d >= 0 && d < D.days.length && episodeOf(state.m, d)) state.d = d;
      else notes.push("no day " + params.get("day") + " for " + D.methods[state.m].name);
    }
    if (!episodeOf(state.m, state.d))
      state.d = D.methods[state.m].episodes.findIndex((e) => e !== null);
    const step = Number(params.get("step"));
    if (params.has("step")) state.step = Number.isInteger(step) && step >= 0 ? step : 0;
    const uav = Number(params.get("uav"));
    if (params.has("uav")) state.uav = Number.isInteger(uav) ? uav : -1;
    const notice = $("notice");
    notice.hidden = notes.length === 0;
    notice.textContent = notes.join("; ");
  }

  function writeHash() {
    const hash = "#method=" + encodeURIComponent(D.methods[state.m].name) + "&day=" + state.d +
                 "&step=" + state.step + (state.uav >= 0 ? "&uav=" + state.uav : "");
    if (location.hash !== hash) history.replaceState(null, "", hash);
  }

  // --- controls ------------------------------------------------------------------------------

  function select(i) {
    state.uav = i === state.uav ? -1 : i;
    state.drawnStep = -1;
    draw();
  }

  function show() {
    loadEpisode();
    $("method").value = state.m;
    $("day").value = state.d;
    for (const option of $("day").options)
      option.disabled = !episodeOf(state.m, Number(option.value));
    state.drawnStep = -1;
    draw();
  }

  function setPlaying(on) {
    state.playing = on;
    $("play").textContent = on ? "\u275a\u275a" : "\u25b6";
    if (!on) {
      state.pos = Math.floor(state.pos);
      state.drawnStep = -1;
      draw();
      return;
    }
    if (state.pos >= ep.t_min.length - 1) state.pos = 0;
    let last = performance.now();
    const tick = (now) => {
      if (!state.playing) return;
      state.pos += (now - last) / 1000 * Number($("speed").value);
      last = now;
      if (state.pos >= ep.t_min.length - 1) {
        state.pos = ep.t_min.length - 1;
        setPlaying(false);
        return;
      }
      draw();
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  function goToStep(s) {
    if (state.playing) setPlaying(false);
    state.pos = Math.max(0, Math.min(ep.t_min.length - 1, s));
    draw();
  }

  function setUpControls() {
    document.title = D.title;
    $("title").textContent = D.title;
    $("method").replaceChildren(...D.methods.map((x, m) => h("option", { value: m }, x.name)));
    $("day").replaceChildren(...D.days.map((x, d) =>
      h("option", { value: d }, x.date + " \u00b7 seed " + x.seed)));
    $("method-picker").hidden = D.methods.length < 2;
    $("day-picker").hidden = D.days.length < 2;
    $("method").addEventListener("change", (e) => {
      setPlaying(false);
      state.m = Number(e.target.value);
      if (!episodeOf(state.m, state.d))
        state.d = D.methods[state.m].episodes.findIndex((x) => x !== null);
      show();
    });
    $("day").addEventListener("change", (e) => {
      setPlaying(false);
      state.d = Number(e.target.value);
      show();
    });
    $("play").addEventListener("click", () => setPlaying(!state.playing));
    $("slider").addEventListener("input", (e) => goToStep(Number(e.target.value)));
    document.addEventListener("keydown", (e) => {
      if (e.target.tagName === "SELECT" || e.target.tagName === "INPUT") return;
      if (e.key === " ") setPlaying(!state.playing);
      else if (e.key === "ArrowRight") goToStep(state.step + 1);
      else if (e.key === "ArrowLeft") goToStep(state.step - 1);
      else return;
      e.preventDefault();
    });
    window.addEventListener("hashchange", () => {
      setPlaying(false);
      readHash();
      show();
    });
  }

  setUpControls();
  startBasemap();
  readHash();
  show();
  body.dataset.ready = "1";
})();
