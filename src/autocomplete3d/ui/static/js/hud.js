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
    cl.className = s.clearance_m == null ? "" : s.clearance_m < 1 ? "danger" : s.clearance_m < 2.5 ? "warn" : "";
    $("time").textContent = s.t.toFixed(1);
    $("viewname").textContent = viewName;
    const prompt = $("prompt");
    let text = null;
    if (st === "suggesting" && suggestion && suggestion.active) {
      const pct = suggestion.probabilities ? ` ${(100 * suggestion.probabilities[suggestion.shape]).toFixed(0)}%` : "";
      text = `${suggestion.shape} orbit suggested${pct}`;
      prompt.style.color = this.colors[suggestion.shape];
      prompt.innerHTML = `${text}<span class="keys">Enter / ✕ A: accept · Backspace / ○ B: reject</span>`;
    } else if (st === "autopilot") {
      text = "autopilot flying the completion";
      prompt.style.color = "#4ade80";
      prompt.innerHTML = `${text}<span class="keys">move a stick to take over · Backspace: stop</span>`;
    } else if (st === "hover") {
      text = "no input: hovering";
      prompt.style.color = "#f87171";
      prompt.innerHTML = `${text}<span class="keys">touch a stick or key to resume</span>`;
    }
    prompt.classList.toggle("hidden", !text);
    prompt.dataset.state = st;
    $("rec").classList.toggle("on", s.recording);
    $("rec").textContent = s.recording ? "■ stop" : "● record";
    $("recinfo").textContent = s.recording ? `${s.record_label} · ${s.recorded_samples} samples` : "";
    this.info = { st, text, speed, s };
  }

  /** Redraw the in-scene HUD (VR only), at most 10 times a second. */
  drawVR(now, presenting) {
    this.mesh.visible = presenting;
    if (!presenting || now - this._lastDraw < 100 || !this.info.s) return;
    this._lastDraw = now;
    const g = this.canvas.getContext("2d");
    const { st, text, speed, s } = this.info;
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
    if (text) { g.font = "bold 36px system-ui, sans-serif"; g.fillText(`${text}  (A accept · B reject)`, 24, 220); }
    this.texture.needsUpdate = true;
  }
}
