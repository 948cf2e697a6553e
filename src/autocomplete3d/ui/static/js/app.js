// autocomplete3d fly: connect, render, send input. The simulation runs in the server.
import { VRButton } from "three/addons/webxr/VRButton.js";
import { BUILDERS, PROTOCOL_VERSION, SERVER_TYPES, checkAgainst, examples, validate } from "./protocol.js";
import { PilotInput } from "./input.js";
import { World3D } from "./scene.js";
import { Hud } from "./hud.js";
import { StudyUi } from "./study.js";

const params = new URLSearchParams(location.search);
const OBSERVER = params.has("observer"); // render and send buttons, but no stick input
const INPUT_HZ = 30;

const dbg = { connected: false, hellos: 0, sessionId: null, state: null, sent: 0, received: 0,
              errors: [], events: [], suggestion: null, completion: null, buttons: [],
              xrPresenting: false, protocolProblems: [], pongs: {}, study: null };
window.__ac3d = dbg;

let schema = null;
let ws = null;
let seq = 0;
let backoff = 250;
let suggestion = null;

const world = new World3D(document.getElementById("view"));
const hud = new Hud(["cylinder", "cone", "box"], { cylinder: "#3b82f6", cone: "#f97316", box: "#22c55e" });
world.fpv.add(hud.mesh);
dbg.world = world;

function send(msg) {
  if (!ws || ws.readyState !== WebSocket.OPEN) return false;
  const problem = schema ? validate(msg, schema, "client") : null;
  if (problem) { dbg.errors.push(problem); console.warn("not sent:", problem); return false; }
  ws.send(JSON.stringify(msg));
  dbg.sent++;
  return true;
}
dbg.send = send;
// shown once the server sends a study message (fly --study); the briefing shows an overview
const study = new StudyUi(send, (phase) => {
  world.setOverview(phase === "briefing");
  hud.setKeyHints(true);
});
dbg.builders = BUILDERS;
dbg.examples = examples;

function onButton(name, device) {
  dbg.buttons.push([name, device]);
  if (study.active && (name === "reset" || name === "record")) return; // a study has neither
  if (name === "accept") send(BUILDERS.accept());
  else if (name === "reject") send(BUILDERS.reject());
  else if (name === "reset") send(BUILDERS.reset());
  else if (name === "record") toggleRecord();
  else if (name === "view") world.cycleView();
  else if (name === "map") world.toggleMap();
}
document.getElementById("mapbtn").addEventListener("click", (e) => { e.target.blur(); onButton("map", "button"); });

let recordIntent = null; // what the last toggle asked for, until a state confirms it
function toggleRecord() {
  const recording = recordIntent ?? Boolean(dbg.state && dbg.state.recording);
  const label = document.getElementById("label").value;
  if (send(recording ? BUILDERS.record("stop") : BUILDERS.record("start", label))) recordIntent = !recording;
}
document.getElementById("rec").addEventListener("click", (e) => { e.target.blur(); toggleRecord(); });
document.getElementById("label").addEventListener("change", (e) => e.target.blur());

const input = new PilotInput(onButton);
dbg.input = input;
hud.setKeyHints(false);
hud.setKeys(input.keySummary());
let lastAxes = "";
function sendInput() {
  hud.setKeys(input.keySummary());
  if (OBSERVER) return;
  const a = input.axes();
  lastAxes = JSON.stringify(a);
  send(BUILDERS.input(++seq, a));
}
input.onChange = sendInput; // key changes go out at once, the rest at INPUT_HZ
setInterval(sendInput, 1000 / INPUT_HZ);

const handlers = {
  hello(msg) {
    if (msg.version !== PROTOCOL_VERSION) {
      hud.banner(`server speaks protocol ${msg.version}, this page ${PROTOCOL_VERSION}: reload`);
      return;
    }
    dbg.hellos++;
    dbg.hello = msg;
    if (msg.session_id !== dbg.sessionId) {
      dbg.sessionId = msg.session_id;
      world.build(msg);
      input.setFullScale(msg.vehicle);
      hud.setKeys(input.keySummary());
      hud.setClasses(msg.labels, msg.colors);
      document.getElementById("assistant-info").textContent =
        msg.assistant.startsWith("no assistant") ? msg.assistant : "";
      suggestion = null;
    }
    hud.banner(null);
  },
  state(msg) {
    dbg.state = msg;
    if (recordIntent === msg.recording) recordIntent = null;
    input.autopilot = msg.assistant === "autopilot"; // keys then take over at once
    world.setState(msg, performance.now());
    hud.update(msg, suggestion, world.viewName);
  },
  suggestion(msg) {
    suggestion = msg.active ? msg : null;
    dbg.suggestion = msg;
    world.setSuggestion(msg);
  },
  completion(msg) {
    dbg.completion = msg;
    world.setCompletion(msg);
  },
  event(msg) {
    dbg.events.push(msg);
    if (msg.kind === "reset") world.clearTrail(), world.clearChangePoints();
  },
  pong(msg) { dbg.pongs[msg.nonce] = performance.now(); },
  error(msg) {
    dbg.errors.push(msg.message);
    console.warn("server dropped a message:", msg.message);
    if (study.active) study.error(msg.message);
  },
  study(msg) {
    dbg.study = msg;
    study.update(msg);
  },
};

function connect() {
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`;
  ws = new WebSocket(url);
  ws.onopen = () => {
    backoff = 250;
    dbg.connected = true;
    hud.setConnection(true, "connected");
    sendInput();
  };
  ws.onmessage = (ev) => {
    dbg.received++;
    let msg;
    try { msg = JSON.parse(ev.data); } catch { dbg.errors.push("bad JSON from server"); return; }
    const h = handlers[msg.type];
    if (!h) { dbg.errors.push(`unknown message ${msg.type}`); return; }
    try { h(msg); } catch (err) { dbg.errors.push(String(err)); console.warn(err); }
  };
  ws.onclose = () => {
    dbg.connected = false;
    hud.setConnection(false, "disconnected: retrying…");
    setTimeout(connect, backoff);
    backoff = Math.min(2000, backoff * 2);
  };
  ws.onerror = () => {}; // onclose follows and retries
}

async function start() {
  for (let i = 0; ; i++) {
    try {
      schema = await (await fetch("/protocol.json", { cache: "no-store" })).json();
      break;
    } catch {
      hud.setConnection(false, "server unreachable: retrying…");
      await new Promise((r) => setTimeout(r, Math.min(2000, 250 * (i + 1))));
    }
  }
  dbg.protocol = schema;
  dbg.protocolProblems = checkAgainst(schema);
  if (dbg.protocolProblems.length) hud.banner(`protocol mismatch: ${dbg.protocolProblems.join("; ")}`);
  if (SERVER_TYPES.some((t) => !(t in handlers))) hud.banner("a server message has no handler");
  connect();
}

const vrButton = VRButton.createButton(world.renderer);
document.getElementById("hud-buttons").appendChild(vrButton); // in the panel: clear of the strip
world.renderer.xr.addEventListener("sessionstart", () => { dbg.xrPresenting = true; });
world.renderer.xr.addEventListener("sessionend", () => { dbg.xrPresenting = false; input.pollXR(null); });

world.renderer.setAnimationLoop((now) => {
  const presenting = world.renderer.xr.isPresenting;
  if (presenting) {
    input.pollXR(world.renderer.xr.getSession());
    const a = JSON.stringify(input.axes());
    if (a !== lastAxes) sendInput();
  }
  hud.drawVR(now, presenting);
  world.render(now);
});

start();
