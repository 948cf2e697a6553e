// Pilot input: keyboard, the Gamepad API (mode 2) and WebXR controllers -> stick axes in
// [-1, 1] (forward, left, up, yaw) plus button presses (accept, reject, record, reset, view,
// map). Dead zone and rates are applied by the server; gamepads and controllers are read as
// they are. Keys are not all-or-nothing (see KEYBOARD): a held key's command ramps up, its
// speed is a level 1-9, and its yaw rate is a setting in deg/s, so an orbit can be held with
// keys (strafe with A/D, keep the object centred with Q/E).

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
                KeyX: "reset", KeyC: "view", KeyM: "map" },
};

/**
 * Keyboard flying. Each setting can be given in the page's URL (?keyspeed=7&keyyaw=15&ramp=0.4)
 * or in window.AC3D_INPUT.keyboard.
 * - rampS (URL `ramp`): a held key's command rises from 0 to its full value over this many
 *   seconds (linearly), so a short tap asks for little and holding asks for more;
 * - releaseS: after release it falls back to 0 over this many seconds;
 * - speedLevel (URL `keyspeed`, keys 1-9, mouse wheel): horizontal speed and climb rate of
 *   the keys, level/9 of full stick (--max-speed-mps, --max-climb-mps; default the vehicle's);
 * - yawRateDegS (URL `keyyaw`): yaw rate of Q/E and the arrows, deg/s (at most the full
 *   stick's yaw rate, --max-yaw-rate-radps), the same at every speed level.
 * While the autopilot flies, a flight key asks for full deflection at once: any key takes over.
 */
export const KEYBOARD = { rampS: 0.6, releaseS: 0.15, speedLevel: 5, yawRateDegS: 20 };
export const SPEED_LEVELS = 9;

const AXES = ["forward", "left", "up", "yaw"];
const clamp = (x, lo = -1, hi = 1) => Math.max(lo, Math.min(hi, x));
// the largest deflection among devices wins (a pilot uses one at a time)
const strongest = (a, b) => (Math.abs(b) > Math.abs(a) ? b : a);

function urlSettings() {
  const q = new URLSearchParams(location.search);
  const out = {};
  const num = (name, key, lo, hi) => {
    if (!q.has(name)) return;
    const v = Number(q.get(name));
    if (Number.isFinite(v)) out[key] = clamp(v, lo, hi);
  };
  num("ramp", "rampS", 0, 5);
  num("keyspeed", "speedLevel", 1, SPEED_LEVELS);
  num("keyyaw", "yawRateDegS", 1, 360);
  return out;
}

export class PilotInput {
  constructor(onButton, target = window) {
    const user = window.AC3D_INPUT || {};
    this.layout = Object.assign({}, LAYOUT, user);
    this.keyboard = Object.assign({}, KEYBOARD, user.keyboard || {}, urlSettings());
    this.keyboard.speedLevel = Math.round(clamp(this.keyboard.speedLevel, 1, SPEED_LEVELS));
    this.onButton = onButton;
    this.keys = new Set();
    this.prev = new Map(); // device button -> was pressed
    this.xrAxes = null;
    this.devices = new Set();
    this.onChange = null;
    this.autopilot = false; // set by the page from each state: keys then take over at once
    // full-stick rates and the dead zone of the server (from hello), to turn settings into axes
    this.full = { speed: 2.0, climb: 0.5, yaw: 1.5, deadZone: 0.08 };
    this.ramp = { forward: 0, left: 0, up: 0, yaw: 0 }; // per axis, in [-1, 1]
    this._lastT = null;
    target.addEventListener("keydown", (e) => this._key(e, true));
    target.addEventListener("keyup", (e) => this._key(e, false));
    target.addEventListener("blur", () => { this.keys.clear(); this.onChange?.(); });
    target.addEventListener("wheel", (e) => {
      if (e.target && e.target.closest && e.target.closest("#study")) return;
      this.setSpeedLevel(this.keyboard.speedLevel + (e.deltaY < 0 ? 1 : -1));
    }, { passive: true });
  }

  /** The server's full-stick rates (hello.vehicle). */
  setFullScale(vehicle) {
    this.full = {
      speed: vehicle.stick_max_speed_mps ?? vehicle.max_horizontal_speed_mps ?? this.full.speed,
      climb: vehicle.stick_max_climb_mps ?? vehicle.max_vertical_speed_mps ?? this.full.climb,
      yaw: vehicle.stick_max_yaw_rate_radps ?? vehicle.max_yaw_rate_radps ?? this.full.yaw,
      deadZone: vehicle.stick_dead_zone ?? this.full.deadZone,
    };
  }

  setSpeedLevel(level) {
    this.keyboard.speedLevel = Math.round(clamp(level, 1, SPEED_LEVELS));
    this.onChange?.();
  }

  /** Fraction of full stick a fully ramped key asks for, per axis. */
  keyFractions() {
    const level = this.keyboard.speedLevel / SPEED_LEVELS;
    const yaw = clamp((this.keyboard.yawRateDegS * Math.PI) / 180 / this.full.yaw, 0, 1);
    return { forward: level, left: level, up: level, yaw };
  }

  /** What the keys fly: speed (m/s), climb (m/s) and yaw rate (deg/s) when fully ramped. */
  keySummary() {
    const f = this.keyFractions();
    return { level: this.keyboard.speedLevel, levels: SPEED_LEVELS,
             speed: f.forward * this.full.speed, climb: f.up * this.full.climb,
             yawDegS: (f.yaw * this.full.yaw * 180) / Math.PI, rampS: this.keyboard.rampS };
  }

  _key(e, down) {
    if (e.target && ["INPUT", "SELECT", "TEXTAREA"].includes(e.target.tagName)) return;
    const digit = /^(Digit|Numpad)([1-9])$/.exec(e.code);
    if (digit) {
      e.preventDefault();
      if (down) this.setSpeedLevel(Number(digit[2]));
      return;
    }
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

  /** Keyboard axes now: each ramps toward its keys' direction (see KEYBOARD). */
  _keyAxes(now) {
    const dt = this._lastT === null ? 0 : clamp((now - this._lastT) / 1000, 0, 0.25);
    this._lastT = now;
    const kb = this.keyboard;
    const up = kb.rampS > 0 ? dt / kb.rampS : 1;
    const down = kb.releaseS > 0 ? dt / kb.releaseS : 1;
    const frac = this.keyFractions();
    const dz = this.full.deadZone;
    const out = {};
    for (const a of AXES) {
      let dir = 0;
      for (const [code, sign] of this.layout.keys[a]) if (this.keys.has(code)) dir += sign;
      dir = clamp(dir);
      let r = this.ramp[a];
      if (dir === 0 || Math.sign(r) === -dir) r = Math.sign(r) * Math.max(0, Math.abs(r) - down);
      if (dir !== 0 && Math.sign(r) !== -dir) r = clamp(r + dir * up);
      this.ramp[a] = r;
      if (this.autopilot && dir !== 0) { out[a] = dir; continue; } // take over at once
      // past the server's dead zone, so the command is |r| * frac of full stick
      out[a] = r === 0 ? 0 : Math.sign(r) * (dz + Math.abs(r) * frac[a] * (1 - dz));
    }
    return out;
  }

  /** Current axes from every device, reading the gamepads now. */
  axes(now = performance.now()) {
    const out = this._keyAxes(now);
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
