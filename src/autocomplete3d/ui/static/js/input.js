// Pilot input: keyboard, the Gamepad API (mode 2) and WebXR controllers -> stick axes in
// [-1, 1] (forward, left, up, yaw) plus button presses (accept, reject, record, reset, view).
// Dead zone and rates are applied by the server; this only reads and maps the devices.

/** Button and axis layout; edit here (or via window.AC3D_INPUT) to remap. */
export const LAYOUT = {
  // Standard-mapping gamepads (PS4 / Xbox): axes 0,1 left stick; 2,3 right stick.
  gamepad: { yaw: 0, up: 1, left: 2, forward: 3,
             buttons: { accept: 0, reject: 1, view: 2, record: 3, reset: 8 } },
  // xr-standard controllers: thumbstick axes 2,3; buttons 4 (A/X), 5 (B/Y).
  xr: { right: { accept: 4, reject: 5 }, left: { record: 4, reset: 5 } },
  keys: {
    forward: [["KeyW", 1], ["KeyS", -1]],
    left: [["KeyA", 1], ["KeyD", -1]],
    up: [["ArrowUp", 1], ["ArrowDown", -1]],
    yaw: [["ArrowLeft", 1], ["ArrowRight", -1], ["KeyQ", 1], ["KeyE", -1]],
  },
  keyButtons: { Enter: "accept", NumpadEnter: "accept", Backspace: "reject", KeyR: "record",
                KeyX: "reset", KeyC: "view" },
};

const AXES = ["forward", "left", "up", "yaw"];
const clamp = (x) => Math.max(-1, Math.min(1, x));
// the largest deflection among devices wins (a pilot uses one at a time)
const strongest = (a, b) => (Math.abs(b) > Math.abs(a) ? b : a);

export class PilotInput {
  constructor(onButton, target = window) {
    this.layout = Object.assign({}, LAYOUT, window.AC3D_INPUT || {});
    this.onButton = onButton;
    this.keys = new Set();
    this.prev = new Map(); // device button -> was pressed
    this.xrAxes = null;
    this.devices = new Set();
    this.onChange = null;
    target.addEventListener("keydown", (e) => this._key(e, true));
    target.addEventListener("keyup", (e) => this._key(e, false));
    target.addEventListener("blur", () => { this.keys.clear(); this.onChange?.(); });
  }

  _key(e, down) {
    if (e.target && ["INPUT", "SELECT", "TEXTAREA"].includes(e.target.tagName)) return;
    const button = this.layout.keyButtons[e.code];
    const isAxis = AXES.some((a) => this.layout.keys[a].some(([code]) => code === e.code));
    if (!button && !isAxis) return;
    e.preventDefault();
    if (button) {
      if (down && !e.repeat) this.onButton(button, "keyboard");
      return;
    }
    const had = this.keys.has(e.code);
    if (down) this.keys.add(e.code); else this.keys.delete(e.code);
    if (had !== down) { this.devices.add("keyboard"); this.onChange?.(); }
  }

  _edge(id, pressed, name, device) {
    const was = this.prev.get(id) || false;
    this.prev.set(id, pressed);
    if (pressed && !was) this.onButton(name, device);
  }

  /** Current axes from every device, reading the gamepads now. */
  axes() {
    const out = { forward: 0, left: 0, up: 0, yaw: 0 };
    for (const a of AXES) {
      let v = 0;
      for (const [code, sign] of this.layout.keys[a]) if (this.keys.has(code)) v += sign;
      out[a] = clamp(v);
    }
    const g = this.layout.gamepad;
    const pads = (navigator.getGamepads ? navigator.getGamepads() : []) || [];
    for (const pad of pads) {
      if (!pad || !pad.connected || !pad.axes || pad.axes.length < 4) continue;
      this.devices.add("gamepad");
      // sticks: up is negative, right is positive; body left and yaw left are positive
      out.yaw = strongest(out.yaw, clamp(-pad.axes[g.yaw]));
      out.up = strongest(out.up, clamp(-pad.axes[g.up]));
      out.left = strongest(out.left, clamp(-pad.axes[g.left]));
      out.forward = strongest(out.forward, clamp(-pad.axes[g.forward]));
      for (const [name, idx] of Object.entries(g.buttons)) {
        const b = pad.buttons[idx];
        this._edge(`pad${pad.index}:${idx}`, !!b && (b.pressed || b.value > 0.5), name, "gamepad");
      }
    }
    if (this.xrAxes) for (const a of AXES) out[a] = strongest(out[a], this.xrAxes[a]);
    return out;
  }

  /** Read the XR controllers of an XR session (call once per XR frame). */
  pollXR(session) {
    if (!session) { this.xrAxes = null; return; }
    const axes = { forward: 0, left: 0, up: 0, yaw: 0 };
    for (const src of session.inputSources) {
      const pad = src.gamepad;
      if (!pad) continue;
      this.devices.add("xr");
      const x = pad.axes.length >= 4 ? pad.axes[2] : (pad.axes[0] || 0);
      const y = pad.axes.length >= 4 ? pad.axes[3] : (pad.axes[1] || 0);
      if (src.handedness === "left") { axes.yaw = clamp(-x); axes.up = clamp(-y); }
      else { axes.left = clamp(-x); axes.forward = clamp(-y); }
      const map = this.layout.xr[src.handedness] || {};
      for (const [name, idx] of Object.entries(map)) {
        const b = pad.buttons[idx];
        this._edge(`xr${src.handedness}:${idx}`, !!b && b.pressed, name, "xr");
      }
    }
    this.xrAxes = axes;
  }
}
