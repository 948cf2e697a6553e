// The browser side of the wire protocol (Python: autocomplete3d/ui/messages.py).
// Builders make every client message; validate() checks a message against /protocol.json.

export const PROTOCOL_VERSION = 2;

const unit = (x) => Math.round(Math.max(-1, Math.min(1, Number(x) || 0)) * 1000) / 1000;

/** One builder per client message type, named as in the schema. */
export const BUILDERS = {
  input: (seq, a) => ({ type: "input", seq, forward: unit(a.forward), left: unit(a.left),
                        up: unit(a.up), yaw: unit(a.yaw) }),
  accept: () => ({ type: "accept" }),
  reject: () => ({ type: "reject" }),
  record: (action, label = null) => ({ type: "record", action, label }),
  reset: () => ({ type: "reset" }),
  ping: (nonce) => ({ type: "ping", nonce }),
  study_join: (participantId) => ({ type: "study_join", participant_id: String(participantId) }),
  study_start: () => ({ type: "study_start" }),
  // ratings: {subscale: 0-100}; choices: the 15 pair winners in the server's pair order, or null
  study_tlx: (trial, condition, ratings, choices = null) => ({
    type: "study_tlx", trial, condition,
    ratings: Object.fromEntries(Object.entries(ratings).map(([k, v]) => [k, Number(v)])),
    choices }),
  study_leave: () => ({ type: "study_leave" }),
};

/** Server message types this page handles (app.js has one handler for each). */
export const SERVER_TYPES = ["hello", "state", "suggestion", "completion", "event", "pong", "error",
                             "study"];

function splitTop(s, sep) {
  // split on sep outside brackets
  const out = []; let depth = 0; let cur = "";
  for (const ch of s) {
    if (ch === "[") depth++;
    if (ch === "]") depth--;
    if (ch === sep && depth === 0) { out.push(cur); cur = ""; } else cur += ch;
  }
  out.push(cur);
  return out;
}

/** Whether value v matches the schema type string t ("float", "vec3", "str|null", ...). */
export function matches(v, t) {
  const alts = splitTop(t, "|");
  if (alts.length > 1) return alts.some((a) => matches(v, a));
  if (t === "null") return v === null;
  if (t === "any") return v !== undefined;
  if (t === "int") return Number.isInteger(v);
  if (t === "float") return typeof v === "number" && Number.isFinite(v);
  if (t === "str") return typeof v === "string";
  if (t === "bool") return typeof v === "boolean";
  if (t === "vec3") return Array.isArray(v) && v.length === 3 && v.every((x) => matches(x, "float"));
  if (t.startsWith("enum[")) return t.slice(5, -1).split(",").includes(String(v));
  if (t.startsWith("list[")) return Array.isArray(v) && v.every((x) => matches(x, t.slice(5, -1)));
  if (t.startsWith("dict[str,")) {
    const inner = t.slice(9, -1);
    return v !== null && typeof v === "object" && !Array.isArray(v) &&
      Object.values(v).every((x) => matches(x, inner));
  }
  return false;
}

/** null if msg is a valid `direction` ("client" / "server") message, else the reason. */
export function validate(msg, schema, direction = "client") {
  const spec = schema?.[direction]?.[msg?.type];
  if (!spec) return `unknown ${direction} message type ${JSON.stringify(msg?.type)}`;
  for (const k of Object.keys(msg)) {
    if (k !== "type" && !(k in spec.fields)) return `${msg.type}: unknown field ${k}`;
  }
  for (const k of spec.required) if (!(k in msg)) return `${msg.type}: missing field ${k}`;
  for (const [k, t] of Object.entries(spec.fields)) {
    if (k in msg && !matches(msg[k], t)) return `${msg.type}.${k}: ${JSON.stringify(msg[k])} is not ${t}`;
  }
  return null;
}

/** Reasons why this page and the schema disagree (empty if they agree). */
export function checkAgainst(schema) {
  const problems = [];
  if (schema.version !== PROTOCOL_VERSION) {
    problems.push(`protocol version ${schema.version} from the server, ${PROTOCOL_VERSION} here`);
  }
  const client = Object.keys(schema.client).sort().join(",");
  if (client !== Object.keys(BUILDERS).sort().join(",")) problems.push(`client types ${client}`);
  const server = Object.keys(schema.server).sort().join(",");
  if (server !== [...SERVER_TYPES].sort().join(",")) problems.push(`server types ${server}`);
  return problems;
}

/** Example of every client message, built by the builders (used by the tests). */
export function examples() {
  return [
    BUILDERS.input(7, { forward: 0.5, left: -0.25, up: 1.2, yaw: -1 }),
    BUILDERS.input(0, {}),
    BUILDERS.accept(),
    BUILDERS.reject(),
    BUILDERS.record("start", "cone"),
    BUILDERS.record("stop"),
    BUILDERS.reset(),
    BUILDERS.ping(42),
    BUILDERS.study_join("P01"),
    BUILDERS.study_start(),
    BUILDERS.study_tlx(2, "assisted", { mental_demand: "70", physical_demand: 40,
      temporal_demand: 55, performance: 20, effort: 65, frustration: 10 }),
    BUILDERS.study_tlx(1, "manual", { mental_demand: 0, physical_demand: 0, temporal_demand: 0,
      performance: 100, effort: 0, frustration: 0 },
      ["mental_demand", "mental_demand", "performance", "effort", "frustration",
       "physical_demand", "performance", "effort", "frustration", "performance",
       "effort", "frustration", "performance", "performance", "effort"]),
    BUILDERS.study_leave(),
  ];
}
