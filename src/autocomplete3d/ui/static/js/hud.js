// The HUD: DOM panels on ordinary screens, and the same content drawn on a canvas texture
// inside the 3D scene (in front of the FPV camera) while in VR.
import * as THREE from "three";

const $ = (id) => document.getElementById(id);
const LABEL = { manual: "MANUAL", suggesting: "SUGGESTING", autopilot: "AUTOPILOT", hover: "HOVER" };

export class Hud {
  constructor(labels, colors) {
    this.setClasses(labels, colors);
    this.canvas = document.createElement("canvas");
    this.canvas.width = 1024;
    this.canvas.height = 256;
    this.texture = new THREE.CanvasTexture(this.canvas);
    this.texture.colorSpace = THREE.SRGBColorSpace;
    this.mesh = new THREE.Mesh(new THREE.PlaneGeometry(1.2, 0.3),
      new THREE.MeshBasicMaterial({ map: this.texture, transparent: true, depthTest: false }));
    this.mesh.position.set(0, -0.42, -1.3);
    this.mesh.renderOrder = 10;
    this.mesh.visible = false;
    this.info = {};
    this._lastDraw = 0;
  }

  setClasses(labels, colors) {
    this.labels = labels;
    this.colors = colors;
    const probs = $("probs");
    probs.innerHTML = "";
    for (const l of labels) {
      const row = document.createElement("div");
      row.className = "prob";
      row.innerHTML = `<span>${l}</span><div class="bar"><div id="bar-${l}"></div></div><b id="p-${l}">–</b>`;
      probs.appendChild(row);
      $(`bar-${l}`).style.background = colors[l];
    }
  }

  setConnection(ok, text) {
    const c = $("conn");
    c.className = `conn ${ok ? "on" : "off"}`;
    c.textContent = text;
  }

  banner(text) {
    const b = $("banner");
    b.textContent = text || "";
    b.classList.toggle("hidden", !text);
  }

  /** The key hints; a study has no recording and no reset (it restarts by itself). */
  setKeyHints(study) {
    const keys = ["WASD move", "↑↓ climb", "Q/E ←→ yaw", "1-9 / wheel key speed",
                  "Enter accept", "Backspace reject", ...(study ? [] : ["R record", "X reset"]),
                  "C view", "M map"];
    $("hud-bottom-right").textContent = keys.join(" · ");
  }

  /** The keyboard's speed level and yaw rate (PilotInput.keySummary()). */
  setKeys(k) {
    $("keyspeed").textContent = `${k.level}/${k.levels} · ${k.speed.toFixed(1)} m/s`;
    $("keyyaw").textContent = k.yawDegS.toFixed(0);
  }

  update(s, suggestion, viewName) {
    const st = s.assistant;
    const badge = $("assistant");
    badge.className = `badge ${st}`;
    badge.textContent = (LABEL[st] || st.toUpperCase()) + (s.collided ? " · COLLIDED" : "");
    for (const l of this.labels) {
      const p = s.probabilities ? s.probabilities[l] : null;
      $(`bar-${l}`).style.width = p == null ? "0%" : `${(100 * p).toFixed(0)}%`;
      $(`p-${l}`).textContent = p == null ? "–" : p.toFixed(2);
    }
    const speed = Math.hypot(...s.velocity);
    $("speed").textContent = speed.toFixed(2);
    $("altitude").textContent = s.position[2].toFixed(2);
    const cl = $("clearance");
    cl.textContent = s.clearance_m == null ? "–" : s.clearance_m.toFixed(1);
    // red below the assistant's safety minimum (0.5 m), yellow below twice that
    cl.className = s.clearance_m == null ? "" : s.clearance_m < 0.5 ? "danger" : s.clearance_m < 1.0 ? "warn" : "";
    $("time").textContent = s.flight_time_s.toFixed(1);
    $("viewname").textContent = viewName;
    $("mapbtn").classList.toggle("on", viewName === "map");
    // the assistant's state in words (computed by the server: autocomplete3d.ui.status)
    const status = s.status;
    const prompt = $("prompt");
    $("status-headline").textContent = status.headline;
    $("status-detail").textContent = status.detail;
    prompt.dataset.state = status.state;
    prompt.dataset.refusal = status.refusal;
    prompt.style.color = status.state === "suggesting" ? (this.colors[status.offer_shape] || "#fbbf24")
      : status.state === "autopilot" ? "#4ade80" : status.state === "hover" ? "#f87171" : "#cbd5e1";
    const notice = $("notice");
    notice.textContent = status.notice;
    notice.dataset.kind = status.notice_kind;
    notice.classList.toggle("hidden", !status.notice);
    $("rec").classList.toggle("on", s.recording);
    $("rec").textContent = s.recording ? "■ stop" : "● record";
    $("recinfo").textContent = s.recording ? `${s.record_label} · ${s.recorded_samples} samples` : "";
    this.info = { st, status, speed, s };
  }

  /** Redraw the in-scene HUD (VR only), at most 10 times a second. */
  drawVR(now, presenting) {
    this.mesh.visible = presenting;
    if (!presenting || now - this._lastDraw < 100 || !this.info.s) return;
    this._lastDraw = now;
    const g = this.canvas.getContext("2d");
    const { st, status, speed, s } = this.info;
    g.clearRect(0, 0, 1024, 256);
    g.fillStyle = "rgba(15,23,42,0.78)";
    g.fillRect(0, 0, 1024, 256);
    g.fillStyle = "#f8fafc";
    g.font = "bold 44px system-ui, sans-serif";
    g.fillText((LABEL[st] || st).toString(), 24, 58);
    g.font = "32px system-ui, sans-serif";
    g.fillText(`${speed.toFixed(1)} m/s   alt ${s.position[2].toFixed(1)} m   clear ${s.clearance_m == null ? "–" : s.clearance_m.toFixed(1)} m`, 330, 56);
    this.labels.forEach((l, i) => {
      const p = s.probabilities ? s.probabilities[l] : 0;
      g.fillStyle = "rgba(255,255,255,0.15)";
      g.fillRect(24 + i * 330, 90, 300, 26);
      g.fillStyle = this.colors[l];
      g.fillRect(24 + i * 330, 90, 300 * (p || 0), 26);
      g.fillStyle = "#f8fafc";
      g.fillText(l, 24 + i * 330, 150);
    });
    g.font = "bold 30px system-ui, sans-serif";
    g.fillText(status.notice || status.headline, 24, 200, 976);
    if (st === "suggesting") { g.font = "26px system-ui, sans-serif"; g.fillText("A accept · B reject", 24, 240); }
    this.texture.needsUpdate = true;
  }
}
