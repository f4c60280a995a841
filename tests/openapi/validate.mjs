// tests/openapi/validate.mjs - live responses of a running aerotether server validated
// against the OpenAPI document it serves (api/openapi.json), with Ajv (JSON Schema 2020-12).
//   node tests/openapi/validate.mjs http://127.0.0.1:PORT
// Drives the API the way a client does: validate, statics, design, a run followed over
// its event stream (every event's data against its schema, by event type), the run, its
// list with filters, PATCH, result, channels, spectrum, trajectory, batches, the problems
// of bad requests. Each response's status must be documented for its operation and its
// body must match that response's schema. Prints one line per check; exit 0 when all pass.
import Ajv2020 from "ajv/dist/2020.js";
import addFormats from "ajv-formats";
import { readFileSync } from "node:fs";

const base = (process.argv[2] || "").replace(/\/$/, "");
if (!base) {
  console.error("usage: node tests/openapi/validate.mjs http://127.0.0.1:PORT");
  process.exit(2);
}
const ID = "https://aerotether.invalid/v1/";
const failures = [];
let checks = 0;

async function getJson(path) {
  const r = await fetch(base + path);
  return r.json();
}

const doc = await getJson("/v1/openapi.json");
const ajv = new Ajv2020({ strict: false, allErrors: true, validateSchema: false });
addFormats(ajv);
ajv.addSchema({ ...doc, $id: ID + "openapi.json" });
for (const name of ["scenario", "design", "batch"]) {
  const s = await getJson(`/v1/${name}.schema.json`);
  ajv.addSchema({ ...s, $id: ID + `${name}.schema.json` });
}

const esc = (s) => s.replace(/~/g, "~0").replace(/\//g, "~1");
function deref(o) {
  while (o && o.$ref && o.$ref.startsWith("#/")) {
    o = o.$ref.slice(2).split("/").reduce((x, k) => x[k.replace(/~1/g, "/").replace(/~0/g, "~")], doc);
  }
  return o;
}
// the operation of a concrete path: templates with {x} segments, literal parts equal
function operation(method, path) {
  const clean = path.split("?")[0];
  for (const [tpl, ops] of Object.entries(doc.paths)) {
    const re = new RegExp("^" + tpl.replace(/[.*+?^$()|[\]\\]/g, "\\$&").replace(/\\?\{[^}]+\\?\}/g, "[^/:]+").replace(/\{[^}]+\}/g, "[^/:]+") + "$");
    if (re.test(clean) && ops[method]) return { tpl, op: ops[method] };
  }
  return null;
}

function check(what, ok, detail) {
  checks++;
  if (ok) {
    console.log(`ok   ${what}`);
  } else {
    console.log(`FAIL ${what}: ${detail}`);
    failures.push(what);
  }
}

// validates one response against its operation's documented response
async function call(method, path, body, headers = {}) {
  const init = { method: method.toUpperCase(), headers: { ...headers } };
  if (body !== undefined) {
    init.body = typeof body === "string" ? body : JSON.stringify(body);
    if (!init.headers["Content-Type"]) init.headers["Content-Type"] = "application/json";
  }
  const r = await fetch(base + path, init);
  const text = await r.text();
  const found = operation(method, path);
  const what = `${method.toUpperCase()} ${path.slice(0, 70)} -> ${r.status}`;
  if (!found) {
    check(what, false, "no operation documents this path");
    return { status: r.status, text };
  }
  const responses = found.op.responses || {};
  const code = String(r.status);
  const resp = deref(responses[code] || responses[code[0] + "XX"] || responses.default);
  if (!resp) {
    check(what, false, `status ${code} is not documented (documented: ${Object.keys(responses).join(", ")})`);
    return { status: r.status, text };
  }
  const ctype = (r.headers.get("content-type") || "").split(";")[0].trim();
  const content = resp.content || {};
  const media = content[ctype] ? ctype : Object.keys(content).find((k) => k === "*/*");
  if (!media) {
    check(what, Object.keys(content).length === 0 && text.length === 0,
      `content type ${ctype} not documented (documented: ${Object.keys(content).join(", ")})`);
    return { status: r.status, text };
  }
  let value = text;
  if (/json$/.test(ctype)) {
    try { value = JSON.parse(text); } catch (e) { check(what, false, "not JSON: " + e.message); return { status: r.status, text }; }
  }
  if (!/json$/.test(ctype)) {
    check(what, true);
    return { status: r.status, text, value };
  }
  // the schema by JSON pointer into the document (response $refs resolved above)
  const key = responses[code] ? code : responses[code[0] + "XX"] ? code[0] + "XX" : "default";
  let ptr;
  if (responses[key].$ref) ptr = responses[key].$ref.slice(1) + `/content/${esc(media)}/schema`;
  else ptr = `/paths/${esc(found.tpl)}/${method}/responses/${key}/content/${esc(media)}/schema`;
  const validate = ajv.getSchema(ID + "openapi.json#" + ptr);
  const ok = validate(value);
  check(what, ok, ok ? "" : ajv.errorsText(validate.errors, { dataVar: "body" }).slice(0, 600));
  return { status: r.status, text, value };
}

function sse(text) {
  const out = [];
  for (const block of text.split("\n\n")) {
    let type = "message", data = "";
    for (const line of block.split("\n")) {
      if (line.startsWith("event: ")) type = line.slice(7);
      else if (line.startsWith("data: ")) data += line.slice(6);
    }
    if (data) out.push({ type, data: JSON.parse(data) });
  }
  return out;
}

// ---- the walk-through ----
await call("get", "/healthz");
await call("get", "/readyz");
await call("get", "/v1/examples");
await call("get", "/v1/examples/lar-spherical");
const lar = JSON.parse(readFileSync("api/examples/lar-spherical.json", "utf8"));
lar.simulation.duration_s = 20;
await call("post", "/v1/validate", lar);
const bad = structuredClone(lar);
bad.simulation.dt_s = 0.05;
bad.simulation.initial = "as_given";
const v = await call("post", "/v1/validate", bad);
check("validate warns on dt and slack", (v.value.warnings || []).length >= 2, JSON.stringify(v.value.warnings));
await call("post", "/v1/validate", { points: [] });
await call("post", "/v1/statics", lar);
await call("post", "/v1/statics", JSON.parse(readFileSync("api/examples/adrde-2000m3-statics.json", "utf8")));
await call("post", "/v1/design", JSON.parse(readFileSync("api/examples/adrde-2000m3.json", "utf8")));
const sub = await call("post", "/v1/runs?label=check:openapi&note=live%20validation", lar);
const id = sub.value.id;
// the event stream until the end: every event's data against its schema
const ev = await fetch(`${base}/v1/runs/${id}/events`);
const evText = await ev.text();
const events = sse(evText);
const evSchemas = deref(doc.paths["/v1/runs/{id}/events"].get.responses["200"])["x-sse-events"] || {};
const seen = new Set();
for (const e of events) {
  const s = evSchemas[e.type];
  if (!s) { check(`event ${e.type}`, false, "no schema for this event type"); continue; }
  const val = ajv.getSchema(ID + "openapi.json" + s.$ref);
  const ok = val(e.data);
  if (!seen.has(e.type) || !ok) check(`event ${e.type}`, ok, ok ? "" : ajv.errorsText(val.errors));
  seen.add(e.type);
}
check("the stream ends with succeeded", events.length && events[events.length - 1].type === "succeeded", evText.slice(-300));
// a run with warnings (slack elements), one that fails (diverges), one cancelled
const ball = {
  name: "openapi-slack",
  points: [{ name: "ground", kind: "fixed", position_m: [0, 0, 0] },
    { name: "balloon", kind: "free", position_m: [0, 0, 100], mass_kg: 50, role: "aerostat",
      body: { diameter_m: 6, net_buoyancy_N: 600 } }],
  lines: [{ name: "tether", from: "ground", to: "balloon", length_m: 110 }],
  environment: { wind: { profile: "power", speed_m_s: 5, direction_deg: 0 } },
  simulation: { duration_s: 5, dt_s: 0.001, initial: "as_given" },
};
const diverging = structuredClone(ball);
diverging.name = "openapi-diverges";
diverging.lines[0].length_m = 100;
diverging.simulation = { duration_s: 10, dt_s: 0.5, output_dt_s: 0.5, initial: "as_given" };
const long = structuredClone(lar);
long.simulation.duration_s = 3000;
for (const [sc, last] of [[ball, "succeeded"], [diverging, "failed"], [long, "cancelled"]]) {
  const s = await call("post", "/v1/runs", sc);
  if (last === "cancelled") await call("post", `/v1/runs/${s.value.id}:cancel`);
  const text = await (await fetch(`${base}/v1/runs/${s.value.id}/events`)).text();
  const evs = sse(text);
  for (const e of evs) {
    const sch = evSchemas[e.type];
    const val = sch && ajv.getSchema(ID + "openapi.json" + sch.$ref);
    const ok = !!val && val(e.data);
    if (!seen.has(e.type) || !ok) check(`event ${e.type}`, ok, val ? ajv.errorsText(val.errors) : "no schema");
    seen.add(e.type);
  }
  check(`${sc.name}: the stream ends with ${last}`, evs.length && evs[evs.length - 1].type === last, text.slice(-200));
  if (last === "failed") await call("get", `/v1/runs/${s.value.id}/result`);
}
check("every event type seen", ["queued", "running", "progress", "warning", "succeeded", "failed", "cancelled"].every((t) => seen.has(t)), [...seen].join(","));
await call("get", `/v1/runs/${id}`);
await call("get", "/v1/runs?label=check:openapi&status=succeeded&limit=1");
await call("get", "/v1/runs?limit=1&created_after=2000-01-01");
await call("get", "/v1/runs?nmae=x");
await call("patch", `/v1/runs/${id}`, { labels: { reviewed: "yes" }, note: "seen" }, { "Content-Type": "application/merge-patch+json" });
await call("patch", `/v1/runs/${id}`, { labels: { "bad key": 1 } }, { "Content-Type": "application/merge-patch+json" });
await call("get", `/v1/runs/${id}/result`);
await call("get", `/v1/runs/${id}/channels`);
await call("get", `/v1/runs/${id}/scenario`);
await call("get", `/v1/runs/${id}/spectrum?channels=aerostat.x,receiver.x`);
await call("get", `/v1/runs/${id}/trajectory?format=json&channels=receiver.x&reduce=minmax&points=50`);
await call("get", `/v1/runs/${id}/trajectory?format=json&t0=5&t1=6`);
await call("get", `/v1/runs/${id}/trajectory?format=csv&t1=1`);
await call("get", `/v1/runs/${id}/report`);
await call("get", `/v1/runs/0123456789abcdef0123456789abcdef`);
await call("get", `/v1/runs/${id}/result?x=1`);
await call("get", "/v1/batches");
await call("get", "/metrics");
await call("get", "/v1/scenario.schema.json");
console.log(`${checks} checks, ${failures.length} failed`);
process.exit(failures.length ? 1 : 0);
