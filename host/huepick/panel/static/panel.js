// The HuePick control panel: camera with click-to-pick and tune, colour sliders, arm state,
// jog pad, joint sliders, settings and Stop.
import { connect, get, post } from "./api.js";

const $ = (selector) => document.querySelector(selector);
const JOINTS = ["base", "shoulder", "elbow", "wrist"];
const HSV = [["hue_lo", 179], ["hue_hi", 179], ["sat_lo", 255], ["sat_hi", 255], ["val_lo", 255], ["val_hi", 255]];
const state = { status: {}, settings: {}, objects: [], plates: {}, sort: {}, colors: {}, events: [] };

// -- Stop: first, and never behind anything else ---------------------------------
function stop() {
  post("/api/stop").catch((error) => log({ event: "panel", error: `stop: ${error.message}` }));
}
$("#stop").addEventListener("click", stop);
document.addEventListener("keydown", (event) => {
  const typing = ["INPUT", "SELECT", "TEXTAREA"].includes(event.target.tagName) && event.target.type !== "range";
  if (event.key === "Escape" || (event.key === " " && !typing)) {
    event.preventDefault();
    stop();
  }
});

// -- messages from the server ----------------------------------------------------
function log(event) {
  const item = document.createElement("li");
  const time = new Date((event.t || Date.now() / 1000) * 1000).toLocaleTimeString();
  const { t, seq, ...shown } = event;
  item.textContent = `${time} ${JSON.stringify(shown)}`;
  $("#events").prepend(item);
  while ($("#events").children.length > 100) $("#events").lastChild.remove();
}

function onMessage({ type, data }) {
  if (type === "snapshot") {
    state.status = data.status || {};
    state.settings = data.settings || {};
    state.pickStep = data.pick_step;
    state.faults = data.faults;
    $("#events").replaceChildren();
    data.events.forEach(log);
    showArmLink(data.error, data.reconnections ? "arm reconnected" : "arm connected");
    buildJoints();
  } else if (type === "status") {
    state.status = data;
  } else if (type === "settings") {
    state.settings = data;
    buildJoints();
  } else if (type === "event") {
    if (data.event === "pick") state.pickStep = data.step;
    if (data.event === "stopped" || data.event === "boot") state.pickStep = null;
    if (data.event === "fault") state.faults = [...(state.faults || []), data];
    jogEvent(data);
    log(data);
  } else if (type === "error") {
    if (jog.waiting) jogFree("jog ended: the arm's link is down");
    log({ event: "link", error: data.error });
    showArmLink(data.error);
  } else if (type === "link") {
    const start = data.boot ? `, the firmware started: ${data.boot.start}` : "";
    log({ event: "link", up: true, reconnections: data.reconnections });
    showArmLink(null, `arm reconnected${start}`);
  } else if (type === "view") {
    Object.assign(state, { objects: data.objects, plates: data.plates, sort: data.sort });
    $("#camera-state").textContent = data.camera.error ? `— ${data.camera.error}` : "";
    if (JSON.stringify(data.colors) !== JSON.stringify(state.colors)) {
      state.colors = data.colors;
      buildColorChoice();
    }
    showObjects();
  }
  showArm();
}

// the serial link to the arm: down (the panel tries the port again every second) or up
function showArmLink(error, upText = "arm connected") {
  $("#arm-link").textContent = error ? `arm link down: ${error}` : upText;
  $("#arm-link").className = `badge ${error ? "bad" : "ok"}`;
}

connect(onMessage, (up) => {
  $("#link-state").textContent = up ? "panel connected" : "panel disconnected";
  $("#link-state").className = `badge ${up ? "ok" : "bad"}`;
});

// -- arm state ----------------------------------------------------------------------
function tipOf(status) {
  return status.tip ? status.tip.map((c) => c.toFixed(1)).join(", ") : "—";
}

function showArm() {
  const s = state.status;
  const angles = s.angles || [];
  const rows = {
    state: s.state || "—",
    joints: angles.map((a, i) => `${JOINTS[i]} ${a}°`).join(", ") || "—",
    tip: s.tip ? tipOf(s) + " mm" : "—",
    pitch: s.pitch !== undefined ? `${s.pitch}°` : "—",
    grip: s.grip || "—",
    "pick step": state.pickStep || "—",
    faults: (state.faults || []).map((f) => f.error).join(", ") || "none",
  };
  $("#arm-values").replaceChildren(...Object.entries(rows).flatMap(([key, value]) => {
    const dt = document.createElement("dt");
    const dd = document.createElement("dd");
    dt.textContent = key;
    dd.textContent = value;
    dd.dataset.key = key;
    return [dt, dd];
  }));
  $("#arm-state").textContent = s.state ? `arm ${s.state}${state.pickStep ? ": " + state.pickStep : ""}` : "";
  angles.forEach((angle, i) => {
    const slider = document.querySelector(`#joints input[data-joint="${JOINTS[i]}"]`);
    if (slider && document.activeElement !== slider) {
      slider.value = angle;
      slider.nextElementSibling.textContent = `${angle}°`;
    }
  });
}

function slider(label, min, max, value, onChange) {
  const wrapper = document.createElement("label");
  const name = document.createElement("span");
  const input = document.createElement("input");
  const shown = document.createElement("output");
  name.textContent = label;
  Object.assign(input, { type: "range", min, max, step: 1, value });
  shown.textContent = value;
  input.addEventListener("input", () => { shown.textContent = input.value; });
  input.addEventListener("change", () => onChange(Number(input.value)));
  wrapper.append(name, input, shown);
  return [wrapper, input];
}

function buildJoints() {
  const s = state.settings;
  if (!("base_lo" in s)) return;
  $("#joints").replaceChildren(...JOINTS.map((joint) => {
    const [wrapper, input] = slider(joint, s[`${joint}_lo`], s[`${joint}_hi`], 0, (deg) =>
      post("/api/joint", { joint, deg }).catch((error) => log({ event: "panel", error: `joint: ${error.message}` })));
    input.dataset.joint = joint;
    return wrapper;
  }));
}

// -- jog and home -------------------------------------------------------------------
// A jog moves from rest, so the pad waits for the end of the one under way (its arrived
// or stopped event) before it takes the next click: clicks meanwhile do not pile up. A jog
// the firmware still refuses (another tab or a script moves the arm) shows the refusal.
const JOG_PATIENCE_MS = 30000;   // frees the pad when a jog's end was lost (the WebSocket dropped)
const jog = { waiting: false, id: null, ended: [], timer: null };

function jogFree(text) {
  clearTimeout(jog.timer);
  Object.assign(jog, { waiting: false, id: null });
  $("#jog-state").textContent = text;
  document.querySelectorAll("[data-jog]").forEach((button) => { button.disabled = false; });
}

function jogEvent(event) {
  if (event.event === "arrived" || event.event === "stopped") {
    jog.ended = [...jog.ended.slice(-19), event.id];  // an end may come before the jog's own reply
  }
  if (!jog.waiting) return;
  if ((jog.id !== null && jog.ended.includes(jog.id)) || event.event === "fault" || event.event === "boot") {
    jogFree(event.event === "arrived" ? "" : `jog ended: ${event.event}${event.why ? ` (${event.why})` : ""}`);
  }
}

async function sendJog(steps) {
  jog.waiting = true;
  document.querySelectorAll("[data-jog]").forEach((button) => { button.disabled = true; });
  $("#jog-state").textContent = "jogging…";
  jog.timer = setTimeout(() => jogFree("no end of the jog came; the pad takes clicks again"), JOG_PATIENCE_MS);
  try {
    const reply = await post("/api/jog", steps);
    jog.id = reply.id;
    jogEvent({});
  } catch (error) {
    jogFree(error.message.startsWith("busy") ? "refused: busy, the arm is still moving" : `jog refused: ${error.message}`);
  }
}

document.querySelectorAll("[data-jog]").forEach((button) => {
  button.addEventListener("click", () => {
    if (!jog.waiting) sendJog({ [button.dataset.jog]: Number($("#jog-step").value) * Number(button.dataset.sign) });
  });
});
$("#home").addEventListener("click", () => post("/api/home").catch((error) => log({ event: "panel", error: error.message })));

// -- camera: click to pick or tune ------------------------------------------------------
function imagePixel(event) {
  const image = $("#camera");
  const box = image.getBoundingClientRect();
  return [(event.clientX - box.left) * image.naturalWidth / box.width,
          (event.clientY - box.top) * image.naturalHeight / box.height];
}

function objectAt([u, v]) {
  return state.objects.find(({ bbox: [x, y, w, h] }) => u >= x - 4 && u <= x + w + 4 && v >= y - 4 && v <= y + h + 4);
}

function pick(object) {
  if (!object.world) {
    log({ event: "panel", error: `the ${object.color} object has no world position (no table calibration)` });
    return;
  }
  const plate = state.sort.plates ? state.sort.plates[object.color] : undefined;
  const body = { x: object.world[0], y: object.world[1] };
  if (plate !== undefined) body.plate = plate;
  post("/api/pick", body).then(() => log({ event: "panel", pick: object.color, world: object.world, plate }))
    .catch((error) => log({ event: "panel", error: `pick: ${error.message}` }));
}

$("#camera").addEventListener("click", async (event) => {
  const pixel = imagePixel(event);
  if (document.querySelector('input[name="click"]:checked').value === "tune") {
    const name = $("#color-name").value;
    try {
      const suggestion = await post("/api/tune", { u: pixel[0], v: pixel[1], name });
      $("#tune-result").textContent = `suggested ${suggestion.range}: ${Math.round(100 * suggestion.inside)}% ` +
        `of the spot, ${(100 * suggestion.outside).toFixed(1)}% of the rest`;
      await post("/api/color", { name, range: suggestion.range });
    } catch (error) {
      $("#tune-result").textContent = `tune: ${error.message}`;
    }
    return;
  }
  const object = objectAt(pixel);
  if (object) pick(object);
});

function showObjects() {
  const rows = state.objects.map((object) => {
    const row = document.createElement("tr");
    const plate = object.on_plate ? `on plate ${object.on_plate}` : `→ ${state.sort.plates?.[object.color] ?? "—"}`;
    const cells = [object.color, object.pixel.join(", "), object.world ? object.world.join(", ") : "—", plate];
    cells.forEach((text) => {
      const cell = document.createElement("td");
      cell.textContent = text;
      row.append(cell);
    });
    const action = document.createElement("td");
    const button = document.createElement("button");
    button.textContent = "pick";
    button.disabled = !object.world || Boolean(object.on_plate);
    button.addEventListener("click", () => pick(object));
    action.append(button);
    row.append(action);
    return row;
  });
  $("#objects tbody").replaceChildren(...rows);
  const sort = state.sort;
  $("#sort-state").textContent = sort.running ? `sorting… ${sort.message}` : sort.message || "";
}

$("#sort").addEventListener("click", () => post("/api/sort").catch((error) => log({ event: "panel", error: `sort: ${error.message}` })));

// -- colour sliders --------------------------------------------------------------------------
function parseRange(spec) {
  const [h, s, v] = spec.split(",").map((pair) => pair.split("-").map(Number));
  return { hue_lo: h[0], hue_hi: h[1], sat_lo: s[0], sat_hi: s[1], val_lo: v[0], val_hi: v[1] };
}

function buildColorChoice() {
  const select = $("#color-name");
  const chosen = select.value;
  select.replaceChildren(...Object.keys(state.colors).map((name) => new Option(name, name)));
  if (chosen in state.colors) select.value = chosen;
  buildHsv();
}

function buildHsv() {
  const name = $("#color-name").value;
  if (!name) return;
  const range = parseRange(state.colors[name]);
  $("#color-range").textContent = state.colors[name];
  $("#hsv").replaceChildren(...HSV.map(([key, max]) => slider(key, 0, max, range[key], (value) => {
    const next = { ...parseRange(state.colors[name]), [key]: value };
    const spec = `${next.hue_lo}-${next.hue_hi},${next.sat_lo}-${next.sat_hi},${next.val_lo}-${next.val_hi}`;
    post("/api/color", { name, range: spec }).catch((error) => { $("#tune-result").textContent = error.message; });
  })[0]));
}
$("#color-name").addEventListener("change", buildHsv);

// -- settings ----------------------------------------------------------------------------
async function loadSettings() {
  const settings = await get("/api/settings");
  const rows = Object.entries(settings).map(([key, value]) => {
    const row = document.createElement("tr");
    const name = document.createElement("td");
    const cell = document.createElement("td");
    const input = document.createElement("input");
    name.textContent = key;
    Object.assign(input, { type: "number", step: "any", value });
    input.dataset.key = key;
    input.dataset.original = value;
    input.addEventListener("input", () => input.classList.toggle("changed", input.value !== input.dataset.original));
    cell.append(input);
    row.append(name, cell);
    return row;
  });
  $("#settings-table tbody").replaceChildren(...rows);
  $("#settings-state").textContent = `${rows.length} settings read`;
}

async function setChanged() {
  const changed = [...document.querySelectorAll("#settings-table input.changed")];
  if (!changed.length) {
    $("#settings-state").textContent = "nothing changed";
    return;
  }
  // one set line takes at most 10 settings, each checked by the firmware before any applies
  for (let first = 0; first < changed.length; first += 10) {
    const body = Object.fromEntries(changed.slice(first, first + 10).map((input) => [input.dataset.key, Number(input.value)]));
    try {
      await post("/api/set", body);
    } catch (error) {
      $("#settings-state").textContent = `refused: ${error.message}; nothing of this group changed`;
      return;
    }
  }
  await loadSettings();
  $("#settings-state").textContent = `set ${changed.length}; not saved yet`;
}

loadSettings().catch((error) => { $("#settings-state").textContent = error.message; });
$("#settings-get").addEventListener("click", () => loadSettings().catch((error) => { $("#settings-state").textContent = error.message; }));
$("#settings-set").addEventListener("click", setChanged);
$("#settings-save").addEventListener("click", async () => {
  if (!confirm("Write the current settings to the arm's EEPROM? They are kept from then on, across resets.")) return;
  try {
    await post("/api/save");
    $("#settings-state").textContent = "saved to EEPROM";
  } catch (error) {
    $("#settings-state").textContent = `save refused: ${error.message}`;
  }
});
