// The study screens of `autocomplete3d fly --study DIR`: participant id, briefing, the strip
// shown while flying, the NASA-TLX form and "study complete". The server holds the study; this
// shows its `study` messages and sends the operator's and participant's answers.
import { BUILDERS } from "./protocol.js";

const $ = (id) => document.getElementById(id);
const PID = /^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$/; // as autocomplete3d.study.human
const NAMES = {
  mental_demand: ["Mental demand", "How mentally demanding was the task?"],
  physical_demand: ["Physical demand", "How physically demanding was the task?"],
  temporal_demand: ["Temporal demand", "How hurried or rushed was the pace of the task?"],
  performance: ["Performance", "How successful were you in doing what you were asked? (0 = perfect, 100 = failure)"],
  effort: ["Effort", "How hard did you have to work to reach your level of performance?"],
  frustration: ["Frustration", "How insecure, discouraged, irritated, stressed and annoyed were you?"],
};
const title = (k) => (NAMES[k] ? NAMES[k][0] : k);

export class StudyUi {
  /** send(msg) -> bool sends a client message; onPhase(phase) on every study message. */
  constructor(send, onPhase = () => {}) {
    this.send = send;
    this.onPhase = onPhase;
    this.touched = new Set(); // TLX sliders the participant has moved
    this.msg = null;
    this.formKey = null; // trial/condition the TLX form was built for
    $("study-join").addEventListener("submit", (e) => { e.preventDefault(); this.join(); });
    $("study-start").addEventListener("click", (e) => { e.target.blur(); this.send(BUILDERS.study_start()); });
    $("study-tlx").addEventListener("submit", (e) => { e.preventDefault(); this.submitTlx(); });
    $("study-weights").addEventListener("change", (e) => {
      $("study-pairs").classList.toggle("hidden", !e.target.checked);
    });
    for (const id of ["study-leave", "study-next", "study-abort"]) {
      $(id).addEventListener("click", (e) => { e.target.blur(); this.send(BUILDERS.study_leave()); });
    }
  }

  get active() { return this.msg !== null; }

  error(text) {
    $("study-error").textContent = text || "";
    $("study-error").classList.toggle("hidden", !text);
  }

  join() {
    const pid = $("study-pid").value.trim();
    if (!PID.test(pid)) {
      this.error("participant id: 1-64 letters, digits, '_', '.', '-', starting with a letter or digit");
      return;
    }
    this.error(null);
    this.send(BUILDERS.study_join(pid));
  }

  submitTlx() {
    const m = this.msg;
    if (!m || m.phase !== "tlx") return;
    const untouched = m.subscales.filter((k) => !this.touched.has(k));
    if (untouched.length) {
      this.error(`rate every scale (move each slider, even to leave it at 50): ${untouched.map(title).join(", ")}`);
      return;
    }
    const ratings = {};
    for (const k of m.subscales) {
      const v = Number($(`tlx-${k}`).value);
      if (!Number.isFinite(v) || v < 0 || v > 100) { this.error(`${title(k)} must be 0-100`); return; }
      ratings[k] = v;
    }
    let choices = null;
    if ($("study-weights").checked) {
      choices = [];
      for (let i = 0; i < m.pairs.length; i++) {
        const picked = document.querySelector(`input[name="pair-${i}"]:checked`);
        if (!picked) { this.error(`pairwise weights: answer all ${m.pairs.length} pairs (pair ${i + 1} is open)`); return; }
        choices.push(picked.value);
      }
    }
    this.error(null);
    this.send(BUILDERS.study_tlx(m.trial, m.condition, ratings, choices));
  }

  buildTlx(m) {
    const key = `${m.participant_id}/${m.trial}/${m.condition}`;
    if (this.formKey === key) return;
    this.formKey = key;
    const sliders = $("study-sliders");
    sliders.innerHTML = "";
    this.touched = new Set();
    for (const k of m.subscales) {
      const row = document.createElement("label");
      row.className = "tlx-row";
      row.innerHTML = `<span class="tlx-name">${title(k)}</span>` +
        `<input type="range" id="tlx-${k}" min="0" max="100" step="5" value="50">` +
        `<b id="tlx-${k}-value" title="not rated yet">–</b><span class="tlx-help">${NAMES[k] ? NAMES[k][1] : ""}</span>`;
      sliders.appendChild(row);
      const input = row.querySelector("input");
      input.classList.add("untouched");
      const touch = () => {
        this.touched.add(k);
        input.classList.remove("untouched");
        $(`tlx-${k}-value`).textContent = input.value;
        $(`tlx-${k}-value`).title = "";
      };
      input.addEventListener("input", touch);
      input.addEventListener("change", touch);
    }
    const pairs = $("study-pairs");
    pairs.innerHTML = "<p class='small'>For each pair, which contributed more to the workload of this flight?</p>";
    m.pairs.forEach((pair, i) => {
      const [a, b] = pair.split("|");
      const row = document.createElement("div");
      row.className = "pair-row";
      row.innerHTML = `<label><input type="radio" name="pair-${i}" value="${a}"> ${title(a)}</label>` +
        `<span>or</span><label><input type="radio" name="pair-${i}" value="${b}"> ${title(b)}</label>`;
      pairs.appendChild(row);
    });
    $("study-weights").checked = false;
    pairs.classList.add("hidden");
  }

  update(m) {
    const first = this.msg === null;
    this.msg = m;
    this.onPhase(m.phase);
    if (first) $("hud-bottom-left").classList.add("hidden"); // no free recording in a study
    if (m.error) this.error(m.error); else if (m.phase !== "flying") this.error(null);
    const ph = m.phase;
    $("study").classList.toggle("hidden", ph === "flying");
    $("study-strip").classList.toggle("hidden", ph !== "flying");
    for (const [id, phases] of [["study-join", ["participant"]], ["study-brief", ["briefing"]],
                                ["study-tlx", ["tlx"]], ["study-done", ["complete"]]]) {
      $(id).classList.toggle("hidden", !phases.includes(ph));
    }
    $("study-leave").classList.toggle("hidden", !["briefing", "tlx"].includes(ph));
    const cond = m.condition ? m.condition.toUpperCase() : "";
    const where = m.trial ? `Trial ${m.trial} of ${m.n_trials} · ${cond} (flight ${m.position} of 2) · ${m.shape}` : "";
    $("study-head").textContent = m.participant_id
      ? `Participant ${m.participant_id}${where ? " · " + where : ""} · step ${Math.min(m.step + 1, m.n_steps)} of ${m.n_steps}`
      : "Human study";
    $("study-text").textContent = m.instructions;
    if (ph === "tlx") this.buildTlx(m);
    if (ph === "flying") {
      $("study-strip-text").textContent = `Trial ${m.trial}/${m.n_trials} · ${cond} · ${m.shape} · ` +
        `${Math.round(100 * m.progress)} % covered` + (m.attempts ? ` · attempt ${m.attempts + 1}` : "");
      $("study-strip").className = `panel study-${m.condition}`;
    }
    if (ph === "participant" && document.activeElement !== $("study-pid")) $("study-pid").focus();
  }
}
