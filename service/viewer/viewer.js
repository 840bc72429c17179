// The vaora viewer: a task's scene, a placement, its rollout and a completion's verdicts, over the
// public HTTP API only (docs/api.md). No framework and no build step; the state lives in the URL
// fragment, so a copied address reproduces the view (docs/viewer.md).

const SCALE = 2; // the 256x256 scene drawn at 2x
const SIZE = 256;
const R_MIN = 2,
  R_MAX = 32,
  R_DEFAULT = 12; // a pixel action's radius range (docs/reward.md)
const SECTIONS = [
  // the breakdown's `details` sections and the components they make
  ["scene", "<scene_answer>", "r_G"],
  ["collision", "<causal_actions_answer>", "r_C"],
  ["placement", "<placement_answer>", "r_P"],
];
const COMPONENTS = [
  "score",
  "gated",
  "grounding",
  "p_success",
  "r_grounding",
  "collision",
  "placement",
  "success",
  "format_ok",
  "reward",
  "expert",
  "status",
];
const HIGHLIGHT = "#f5a300",
  EVENT = "#d6336c",
  PROPOSAL = "#f34f46";

const $ = (root, selector) => root.querySelector(selector);
const fmt = (v) =>
  typeof v === "number" ? String(Number(v.toFixed(6))) : v === null || v === undefined ? "—" : String(v);
const el = (tag, props = {}, ...children) => {
  const node = Object.assign(document.createElement(tag), props);
  node.append(...children.filter((c) => c !== null && c !== undefined));
  return node;
};
const cell = (tag, value, extra = {}) => el(tag, { textContent: fmt(value), ...extra }, null);
const numberCell = (value) => {
  const td = cell("td", value);
  td.dataset.value = JSON.stringify(value ?? null);
  return td;
};

class ApiError extends Error {
  constructor(status, error) {
    super(`${status} ${error.code || ""}${error.field ? ` (${error.field})` : ""}: ${error.message || ""}`);
    this.status = status;
    this.error = error;
  }
}

async function api(path, body) {
  const init =
    body === undefined
      ? {}
      : {
          method: "POST",
          headers: { "content-type": "application/json" },
          body: JSON.stringify(body),
        };
  const response = await fetch(path, init);
  const type = response.headers.get("content-type") || "";
  const data = type.includes("json") ? await response.json() : await response.arrayBuffer();
  if (!response.ok)
    throw new ApiError(response.status, (data && data.error) || { message: response.statusText });
  return data;
}

// The GIF's frames as bitmaps (WebCodecs ImageDecoder), so the page can step, scrub and mark them.
async function decodeGif(bytes) {
  if (!("ImageDecoder" in window)) return null;
  const decoder = new ImageDecoder({ data: bytes, type: "image/gif" });
  await decoder.tracks.ready;
  const frames = [];
  for (let i = 0; i < decoder.tracks.selectedTrack.frameCount; i++) {
    const { image } = await decoder.decode({ frameIndex: i });
    frames.push(await createImageBitmap(image));
    image.close();
  }
  decoder.close();
  return frames;
}

const parseNumbers = (text) => (text.match(/-?\d+(?:\.\d+)?/g) || []).map(Number);
const actionText = (action) => (action ? `[${action.map((v) => fmt(v)).join(", ")}]` : "");
const clampR = (r) => Math.max(R_MIN, Math.min(R_MAX, Math.round(r)));
const eventText = (e) =>
  `${e.subject} → ${e.target} at [${e.point.map(fmt).join(", ")}]` +
  `${e.direction ? ` ${e.direction}` : ""}${e.rotation ? ` ${e.rotation}` : ""}${e.step === undefined ? "" : `, step ${e.step}`}`;

class Pane {
  constructor(app, name) {
    this.app = app;
    this.name = name;
    this.root = document.getElementById("pane-template").content.firstElementChild.cloneNode(true);
    this.root.dataset.pane = name;
    this.root.setAttribute("aria-busy", "false");
    this.root.setAttribute("aria-label", `pane ${name.toUpperCase()}`);
    $(this.root, ".pane-name").textContent = name.toUpperCase();
    this.canvas = $(this.root, "canvas");
    this.ctx = this.canvas.getContext("2d");
    this.reset();
    this.bind();
  }

  reset() {
    this.taskImage = null;
    this.gifImage = null;
    this.action = null;
    this.outcome = null;
    this.frames = null;
    this.frame = 0;
    this.breakdown = null;
    this.ownOutcome = null;
    this.highlight = null;
    this.timer = null;
  }

  field(selector) {
    return $(this.root, selector);
  }

  bind() {
    const c = this.canvas;
    c.addEventListener("pointerdown", (e) => this.press(e));
    c.addEventListener("pointermove", (e) => this.move(e));
    c.addEventListener("pointerup", () => this.release());
    c.addEventListener("pointerleave", () => {
      this.field(".tip").hidden = true;
    });
    c.addEventListener("keydown", (e) => this.key(e));
    this.field(".action-form").addEventListener("submit", (e) => {
      e.preventDefault();
      this.run();
    });
    this.field(".reward-form").addEventListener("submit", (e) => {
      e.preventDefault();
      this.score();
    });
    this.field(".action").addEventListener("change", () => this.typed());
    this.field(".play").addEventListener("click", () => this.toggle());
    this.field(".frame").addEventListener("input", (e) => this.show(Number(e.target.value)));
    for (const f of [".completion", ".outcome-json", ".expert", ".tool"]) {
      this.field(f).addEventListener("change", () => this.app.save());
    }
  }

  // --- state in the URL ---
  state() {
    return {
      action: this.field(".action").value,
      tool: this.field(".tool").value,
      completion: this.field(".completion").value,
      outcome: this.field(".outcome-json").value,
      expert: this.field(".expert").value,
    };
  }

  restore(state) {
    this.field(".action").value = state.action || "";
    this.field(".completion").value = state.completion || "";
    this.field(".outcome-json").value = state.outcome || "";
    this.field(".own-outcome").open = Boolean(state.outcome);
    this.field(".expert").value = state.expert || "";
    if (state.tool) this.field(".tool").value = state.tool;
    this.action = this.readAction(false);
  }

  // --- the task ---
  async setTask(task) {
    this.stop();
    this.task = task;
    this.outcome = null;
    this.ownOutcome = null;
    this.breakdown = null;
    this.highlight = null;
    this.field(".verdicts").replaceChildren();
    this.field(".totals").replaceChildren();
    this.field(".outcome").replaceChildren();
    this.field(".experts").hidden = true;
    this.setError("");
    const tools = this.app.config.tools[task.env];
    this.field(".tool-label").hidden = !tools;
    this.field(".tool").replaceChildren(
      ...(tools || []).map((t) => el("option", { value: t, textContent: t })),
    );
    this.setFrames(null);
    this.taskImage = null;
    this.taskImage = await loadImage(task.image);
    this.draw();
  }

  objects() {
    if (this.ownOutcome) return this.ownOutcome.objects || [];
    return (this.outcome && this.outcome.objects) || (this.task && this.task.objects) || [];
  }

  events() {
    return (this.ownOutcome || this.outcome || {}).events || [];
  }

  // --- placing the ball ---
  point(e) {
    const box = this.canvas.getBoundingClientRect();
    return [
      Math.round(((e.clientX - box.left) / box.width) * SIZE),
      Math.round(((e.clientY - box.top) / box.height) * SIZE),
    ];
  }

  press(e) {
    const [x, y] = this.point(e);
    this.canvas.setPointerCapture(e.pointerId);
    this.drag = [x, y];
    this.propose([x, y, this.action ? this.action[2] : R_DEFAULT]);
  }

  move(e) {
    const [x, y] = this.point(e);
    if (this.drag) {
      const d = Math.hypot(x - this.drag[0], y - this.drag[1]);
      if (d >= R_MIN) this.propose([this.drag[0], this.drag[1], clampR(d)]);
    }
    this.hover(x, y, e);
  }

  release() {
    if (this.drag) {
      this.drag = null;
      this.app.save();
    }
  }

  key(e) {
    const step = e.shiftKey ? 10 : 1;
    const [x, y, r] = this.action || [SIZE / 2, SIZE / 2, R_DEFAULT];
    const moves = {
      ArrowLeft: [x - step, y, r],
      ArrowRight: [x + step, y, r],
      ArrowUp: [x, y - step, r],
      ArrowDown: [x, y + step, r],
      "+": [x, y, clampR(r + 1)],
      "=": [x, y, clampR(r + 1)],
      "-": [x, y, clampR(r - 1)],
    };
    if (e.key === "Enter") {
      e.preventDefault();
      this.run();
      return;
    }
    if (!(e.key in moves)) return;
    e.preventDefault();
    this.propose(moves[e.key]);
    this.app.save();
  }

  propose(action) {
    this.action = action;
    this.field(".action").value = actionText(action);
    if (this.frames || this.outcome) {
      this.stop();
      this.setFrames(null);
      this.outcome = null;
    }
    this.draw();
  }

  readAction(strict = true) {
    // [x, y, r]; a tool placement (Virtual Tools) may leave out r
    const numbers = parseNumbers(this.field(".action").value);
    if (numbers.length === 3) return numbers;
    if (numbers.length === 2 && !this.field(".tool-label").hidden) return [...numbers, R_DEFAULT];
    if (strict) this.setError("action: give three numbers [x, y, r] in image pixels (y = 0 at the top)");
    return null;
  }

  typed() {
    // a bad entry stays in the field, with the error beside it
    const action = this.readAction();
    if (action) {
      this.setError("");
      this.propose(action);
    }
    this.app.save();
  }

  hover(x, y, e) {
    const tip = this.field(".tip");
    const hit = this.objects()
      .map((o, i) => ({ o, i }))
      .filter(({ o }) => x >= o.bbox[0] && x <= o.bbox[2] && y >= o.bbox[1] && y <= o.bbox[3])
      .sort((a, b) => area(a.o.bbox) - area(b.o.bbox))[0];
    const ball = this.action && Math.hypot(x - this.action[0], y - this.action[1]) <= this.action[2];
    if (!hit && !ball) {
      tip.hidden = true;
      return;
    }
    tip.textContent = ball
      ? `RED BALL ${actionText(this.action)}`
      : `${hit.o.name} #${hit.i} at [${fmt(hit.o.x)}, ${fmt(hit.o.y)}], size ${fmt(hit.o.size)}, ${hit.o.label || ""}`;
    tip.style.left = `${e.offsetX + 14}px`;
    tip.style.top = `${e.offsetY + 14}px`;
    tip.hidden = false;
  }

  // --- the rollout ---
  body() {
    const body = {
      env: this.task.env,
      task_id: this.task.task_id,
      action: this.action,
      action_space: "pixel",
    };
    if (!this.field(".tool-label").hidden) body.tool = this.field(".tool").value;
    return body;
  }

  async run(action) {
    if (action) this.propose(action);
    else this.action = this.readAction();
    if (!this.action || !this.task) return;
    this.setError("");
    this.stop();
    this.ownOutcome = null;
    const body = this.body();
    const query = new URLSearchParams({
      env: body.env,
      task_id: body.task_id,
      action: body.action.join(","),
      action_space: "pixel",
    });
    if (body.tool) query.set("tool", body.tool);
    this.app.save();
    await this.busy(async () => {
      const [outcome, gif] = await Promise.all([api("/simulate", body), api(`/simulate.gif?${query}`)]);
      this.outcome = outcome;
      this.setFrames(await decodeGif(gif), gif);
      this.showOutcome(outcome);
      this.play();
      this.busy(() => this.experts(body, outcome)); // not awaited: the verdicts need not wait for p
    });
  }

  async busy(fn) {
    // aria-busy while a request of this pane is out (screen readers and tests wait on it)
    this.pending = (this.pending || 0) + 1;
    this.root.setAttribute("aria-busy", "true");
    try {
      await fn();
    } catch (err) {
      this.setError(err.message);
    } finally {
      this.pending -= 1;
      if (!this.pending) this.root.setAttribute("aria-busy", "false");
    }
  }

  setFrames(frames, gif) {
    this.frames = frames;
    this.gifImage = null;
    const slider = this.field(".frame");
    slider.max = String(frames ? frames.length - 1 : 0);
    slider.value = "0";
    slider.disabled = !frames;
    this.field(".play").disabled = !frames;
    this.field(".ticks").replaceChildren();
    this.field(".frame-info").textContent = "";
    if (!frames && gif) this.gifFallback(gif);
    if (frames) for (const [i, e] of this.events().entries()) this.tick(i, e);
    this.frame = 0;
  }

  gifFallback(gif) {
    // no ImageDecoder: let the browser animate the GIF as a picture
    this.gifImage = new Image();
    this.gifImage.onload = () => this.draw();
    this.gifImage.src = URL.createObjectURL(new Blob([gif], { type: "image/gif" }));
  }

  stride() {
    return this.app.config.gif.frame_every[this.task.env] || 1;
  }

  // Frames are recorded every `stride` steps from step 0, and once more at the end.
  frameOf(step) {
    return Math.min(this.frames.length - 1, Math.ceil(step / this.stride()));
  }

  stepText(frame) {
    // the last frame is the end: solved, step 1000, or the step everything fell asleep
    return frame === this.frames.length - 1
      ? `end (the outcome's steps: ${this.outcome.steps})`
      : `step ${frame * this.stride()}`;
  }

  tick(i, event) {
    const frame = this.frameOf(event.step);
    const label = event.subject === "ACTION" ? "first collision" : "chain";
    const button = el("button", {
      type: "button",
      className: `tick tick-${event.subject.toLowerCase()}`,
      textContent: label,
      title: eventText(event),
    });
    button.dataset.frame = String(frame);
    button.style.left = `${(frame / Math.max(1, this.frames.length - 1)) * 100}%`;
    button.addEventListener("click", () => {
      this.stop();
      this.highlight = { kind: "event", index: i };
      this.show(frame);
    });
    this.field(".ticks").append(button);
  }

  show(frame) {
    this.frame = frame;
    this.field(".frame").value = String(frame);
    const marks = this.events()
      .filter((e) => this.frameOf(e.step) === frame)
      .map((e) => (e.subject === "ACTION" ? "first collision" : "chain"));
    this.field(".frame-info").textContent =
      `frame ${frame + 1}/${this.frames.length} · ${this.stepText(frame)}` +
      (marks.length ? ` · ${marks.join(", ")}` : "");
    this.draw();
  }

  play() {
    if (!this.frames) return;
    this.stop();
    if (this.frame >= this.frames.length - 1) this.show(0);
    this.field(".play").textContent = "Pause";
    this.timer = setInterval(() => {
      if (this.frame >= this.frames.length - 1) {
        this.stop();
        return;
      }
      this.show(this.frame + 1);
    }, this.app.config.gif.frame_ms);
  }

  stop() {
    if (this.timer) clearInterval(this.timer);
    this.timer = null;
    this.field(".play").textContent = "Play";
  }

  toggle() {
    if (this.timer) this.stop();
    else this.play();
  }

  showOutcome(outcome) {
    const events = outcome.events || [];
    const find = (subject) => events.find((e) => e.subject === subject);
    const rows = [
      ["status", outcome.status + (outcome.invalid_reason ? ` (${outcome.invalid_reason})` : "")],
      ["steps", outcome.steps],
      [
        "executed",
        outcome.action
          ? `[${fmt(outcome.action.x)}, ${fmt(outcome.action.y)}, ${fmt(outcome.action.r)}]`
          : "—",
      ],
      ["first collision", find("ACTION") ? eventText(find("ACTION")) : "none"],
      ["chain", find("CHAIN") ? eventText(find("CHAIN")) : "none"],
    ];
    this.field(".outcome").replaceChildren(
      ...rows.flatMap(([k, v]) => [
        el("dt", { textContent: k }),
        el("dd", { textContent: fmt(v), className: k.replace(" ", "-") }),
      ]),
    );
  }

  async experts(body, outcome) {
    const table = this.field(".experts");
    const rows = [["sim (simulator's result)", outcome.status === "SOLVED" ? 1 : 0]];
    const config = this.app.config;
    const asks = [];
    if (config.expert_envs.includes(body.env)) {
      for (const split of config.expert_splits)
        asks.push([`dqn ${split}`, { expert: "dqn", expert_split: split }]);
      asks.push(["mc", { expert: "mc" }]);
      asks.push(["hybrid", { expert: "hybrid" }]);
    }
    const answers = await Promise.all(
      asks.map(([, extra]) =>
        api("/dqn", {
          env: body.env,
          task_id: body.task_id,
          actions: [body.action],
          action_space: "pixel",
          ...extra,
        }).then(
          (r) => r.p_success[0],
          (err) => err.message,
        ),
      ),
    );
    asks.forEach(([name], i) => rows.push([name, answers[i]]));
    $(table, "tbody").replaceChildren(
      ...rows.map(([name, p]) => el("tr", {}, cell("th", name, { scope: "row" }), numberCell(p))),
    );
    table.hidden = false;
  }

  // --- the completion ---
  async score() {
    this.setError("");
    let text = this.field(".completion").value;
    let item = {};
    if (text.trim().startsWith("{")) {
      try {
        item = JSON.parse(text);
      } catch (err) {
        this.setError(`completion: not a JSON line (${err.message})`);
        return;
      }
      if (typeof item.reward === "object" && item.reward !== null && item.completion === undefined) {
        return this.busy(async () => {
          // a `vaora reward` output line: its breakdown as scored
          if (item.task_id && item.task_id !== this.task.task_id)
            await this.app.loadTask(item.env || this.task.env, item.task_id);
          await this.showBreakdown(item.reward, null, item);
        });
      }
      text = item.completion;
    }
    const own = this.field(".outcome-json").value.trim();
    let base;
    try {
      base = own
        ? { outcome: JSON.parse(own) }
        : { env: item.env || this.task.env, task_id: item.task_id || this.task.task_id };
    } catch (err) {
      this.setError(`outcome: not JSON (${err.message})`);
      return;
    }
    base.completion = text || "";
    const expert = this.field(".expert").value || item.expert;
    if (expert) base.expert = expert;
    if (item.expert_split) base.expert_split = item.expert_split;
    if (!own && !this.field(".tool-label").hidden) base.tool = item.tool || this.field(".tool").value;
    this.app.save();
    await this.busy(async () => {
      if (!own && base.task_id !== this.task.task_id) await this.app.loadTask(base.env, base.task_id);
      const breakdown = await api("/reward", base);
      const presets = await this.presets(base, breakdown);
      await this.showBreakdown(breakdown, presets, base);
    });
  }

  async presets(base, breakdown) {
    const config = this.app.config;
    if (!config.reward_field)
      return {
        source: "computed in the page from the measured components",
        rows: config.presets.map((name) => [name, ...combine(name, breakdown)]),
      };
    const { results } = await api("/reward", {
      items: config.presets.map((name) => ({ ...base, reward: name })),
    });
    return {
      source: "from /reward, one item per preset",
      rows: config.presets.map((name, i) => {
        const r = results[i];
        return r.error ? [name, r.error.message, null, null] : [name, r.gated, r.grounding, r.score];
      }),
    };
  }

  async showBreakdown(breakdown, presets, base) {
    this.breakdown = breakdown;
    this.highlight = null;
    if (base.outcome) {
      this.stop();
      this.ownOutcome = base.outcome;
      this.outcome = null;
      this.setFrames(null);
      this.action = base.outcome.action
        ? [base.outcome.action.x, base.outcome.action.y, base.outcome.action.r]
        : null;
      this.field(".action").value = actionText(this.action);
      this.showOutcome({
        ...base.outcome,
        status: base.outcome.action_status,
        steps: base.outcome.steps ?? null,
      });
      this.draw();
    } else {
      this.ownOutcome = null;
      if (breakdown.action && this.task) await this.run(breakdown.action.map(Number));
    }
    this.renderVerdicts(breakdown);
    this.renderTotals(breakdown, presets);
    this.app.compareTotals();
  }

  renderVerdicts(breakdown) {
    const config = this.app.config;
    const details = breakdown.details || {};
    const tables = SECTIONS.map(([section, tag, symbol]) => {
      const rows = (details[section] || []).map((v) => {
        const points =
          v.reason === "matched"
            ? config.weights[section] * v.score
            : -config.weights[section] * config.penalties[section];
        const tr = el(
          "tr",
          { tabIndex: 0, className: v.reason === "matched" ? "ok" : "bad" },
          cell("td", v.index),
          cell("td", v.text, { className: "text" }),
          cell("td", v.reason, { className: "reason" }),
          numberCell(v.score),
          numberCell(Number(points.toFixed(6))),
          cell("td", this.matchText(section, v.match)),
        );
        const on = () => {
          this.highlight = { kind: section, index: v.match, line: v };
          this.draw();
        };
        const off = () => {
          this.highlight = null;
          this.draw();
        };
        tr.addEventListener("mouseenter", on);
        tr.addEventListener("focus", on);
        tr.addEventListener("mouseleave", off);
        tr.addEventListener("blur", off);
        return tr;
      });
      const total = {
        scene: breakdown.r_grounding ?? breakdown.grounding,
        collision: breakdown.collision,
        placement: breakdown.placement,
      }[section];
      const caption = el(
        "caption",
        {},
        `${tag}: ${symbol} = `,
        el("span", { className: "total", textContent: fmt(total) }),
        ` (w ${fmt(config.weights[section])}, bad line −${fmt(config.weights[section] * config.penalties[section])}; sum clamped to [0, 1])`,
      );
      return el(
        "table",
        { className: `verdict ${section}` },
        caption,
        el(
          "thead",
          {},
          el(
            "tr",
            {},
            ...["#", "line", "verdict", "s", "points", "matched"].map((h) =>
              el("th", { scope: "col", textContent: h }),
            ),
          ),
        ),
        el(
          "tbody",
          {},
          ...(rows.length
            ? rows
            : [el("tr", {}, el("td", { colSpan: 6, className: "muted", textContent: "no lines" }))]),
        ),
      );
    });
    const action = el(
      "p",
      { className: "action-verdict" },
      "<action>: ",
      el("strong", { textContent: fmt(details.action) }),
      ` ${actionText(breakdown.action)}`,
      details.truncated ? " · truncated" : "",
      breakdown.format_ok ? "" : " · format not ok",
    );
    this.field(".verdicts").replaceChildren(action, ...tables);
  }

  matchText(section, match) {
    if (match === null || match === undefined) return "—";
    if (section === "collision") {
      const e = this.events()[match];
      return e ? `event ${match}: ${e.subject} → ${e.target}` : `event ${match}`;
    }
    const o = this.objects()[match];
    return o ? `${o.name} #${match}` : `object ${match}`;
  }

  renderTotals(breakdown, presets) {
    const rows = COMPONENTS.filter((k) => k in breakdown).map((k) => {
      const tr = el(
        "tr",
        {},
        cell("th", k, { scope: "row" }),
        numberCell(breakdown[k]),
        el("td", { className: "delta" }),
      );
      tr.dataset.key = k;
      return tr;
    });
    const components = el(
      "table",
      { className: "components" },
      el("caption", { textContent: "components" }),
      el(
        "thead",
        {},
        el("tr", {}, ...["", "value", "B − A"].map((h) => el("th", { scope: "col", textContent: h }))),
      ),
      el("tbody", {}, ...rows),
    );
    const nodes = [components];
    if (presets) {
      nodes.push(
        el(
          "table",
          { className: "presets" },
          el("caption", { textContent: `presets (${presets.source})` }),
          el(
            "thead",
            {},
            el(
              "tr",
              {},
              ...["preset", "gated", "grounding", "score"].map((h) =>
                el("th", { scope: "col", textContent: h }),
              ),
            ),
          ),
          el(
            "tbody",
            {},
            ...presets.rows.map(([name, ...values]) => {
              const tr = el(
                "tr",
                { className: name === breakdown.reward ? "current" : "" },
                cell("th", name, { scope: "row" }),
                ...values.map(numberCell),
              );
              tr.dataset.preset = name;
              return tr;
            }),
          ),
        ),
      );
    }
    this.field(".totals").replaceChildren(...nodes);
  }

  setError(text) {
    this.field(".error").textContent = text;
  }

  // --- drawing ---
  draw() {
    const ctx = this.ctx;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.imageSmoothingEnabled = false;
    const frame = this.frames && this.frames[this.frame];
    if (frame) ctx.drawImage(frame, 0, 0, this.canvas.width, this.canvas.height);
    else if (this.gifImage) ctx.drawImage(this.gifImage, 0, 0, this.canvas.width, this.canvas.height);
    else if (this.taskImage && !this.ownOutcome)
      ctx.drawImage(this.taskImage, 0, 0, this.canvas.width, this.canvas.height);
    ctx.setTransform(SCALE, 0, 0, SCALE, 0, 0);
    if (this.ownOutcome) this.schematic();
    if (this.action && !frame) this.ball(this.action);
    this.eventMarks(frame);
    if (this.highlight) this.drawHighlight();
  }

  schematic() {
    // an outcome of the caller's own: its objects' boxes, coloured by their names
    const ctx = this.ctx;
    for (const o of this.objects()) {
      const [x0, y0, x1, y1] = o.bbox;
      ctx.fillStyle = (o.name || "gray").split(" ")[0].toLowerCase();
      ctx.beginPath();
      if (/BALL/.test(o.name))
        ctx.ellipse((x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2, 0, 0, 2 * Math.PI);
      else ctx.rect(x0, y0, x1 - x0, y1 - y0);
      ctx.globalAlpha = /JAR/.test(o.name) ? 0.4 : 0.85;
      ctx.fill();
      ctx.globalAlpha = 1;
    }
  }

  ball([x, y, r]) {
    const ctx = this.ctx;
    ctx.beginPath();
    ctx.arc(x, y, r, 0, 2 * Math.PI);
    ctx.fillStyle = "rgba(243, 79, 70, 0.55)";
    ctx.fill();
    ctx.lineWidth = 1;
    ctx.strokeStyle = PROPOSAL;
    ctx.stroke();
  }

  eventMarks(frame) {
    this.events().forEach((e, i) => {
      const at = frame ? this.frameOf(e.step) : 0;
      if (frame && this.frame < at) return;
      this.mark(
        e.point,
        e.subject === "ACTION" ? "1st collision" : "chain",
        frame && this.frame === at,
        EVENT,
        e.subject === "ACTION" ? -6 : 10,
      );
    });
  }

  mark([x, y], label, strong, color, dy = -6) {
    const ctx = this.ctx;
    ctx.strokeStyle = color;
    ctx.fillStyle = color;
    ctx.lineWidth = strong ? 1.5 : 0.75;
    ctx.beginPath();
    ctx.arc(x, y, strong ? 7 : 4, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(x - 9, y);
    ctx.lineTo(x + 9, y);
    ctx.moveTo(x, y - 9);
    ctx.lineTo(x, y + 9);
    ctx.stroke();
    ctx.font = `${strong ? "bold " : ""}6px sans-serif`;
    ctx.fillText(label, Math.min(x + 8, SIZE - 40), Math.min(Math.max(y + dy, 8), SIZE - 2));
  }

  drawHighlight() {
    const { kind, index, line } = this.highlight;
    const ctx = this.ctx;
    if (kind === "event" || kind === "collision") {
      const e = this.events()[index];
      if (e) this.mark(e.point, `${e.subject} → ${e.target}`, true, HIGHLIGHT, -16);
      return;
    }
    if (
      kind === "placement" &&
      line &&
      line.reason === "matched" &&
      (index === null || index === undefined)
    ) {
      this.grid([0, 0, SIZE, SIZE], true); // WHOLE SCENE: the scene's thirds
      return;
    }
    const o = this.objects()[index];
    if (!o) return;
    const [x0, y0, x1, y1] = o.bbox;
    ctx.lineWidth = 1.5;
    ctx.strokeStyle = HIGHLIGHT;
    ctx.strokeRect(x0 - 1, y0 - 1, x1 - x0 + 2, y1 - y0 + 2);
    ctx.fillStyle = HIGHLIGHT;
    ctx.font = "bold 7px sans-serif";
    ctx.fillText(o.name, Math.min(x0, SIZE - 50), y0 > 10 ? y0 - 3 : y1 + 8);
    if (kind === "placement") this.grid(o.bbox, false);
  }

  grid([x0, y0, x1, y1], thirds) {
    // the 3x3 grid a placement label is read on
    const ctx = this.ctx;
    const xs = thirds ? [SIZE / 3, (2 * SIZE) / 3] : [x0, x1],
      ys = thirds ? [SIZE / 3, (2 * SIZE) / 3] : [y0, y1];
    ctx.setLineDash([3, 3]);
    ctx.lineWidth = 0.75;
    ctx.strokeStyle = HIGHLIGHT;
    ctx.beginPath();
    for (const x of xs) {
      ctx.moveTo(x, 0);
      ctx.lineTo(x, SIZE);
    }
    for (const y of ys) {
      ctx.moveTo(0, y);
      ctx.lineTo(SIZE, y);
    }
    ctx.stroke();
    ctx.setLineDash([]);
    if (this.action) this.mark(this.action.slice(0, 2), "ball centre", true, HIGHLIGHT);
  }
}

const area = ([x0, y0, x1, y1]) => (x1 - x0) * (y1 - y0);

function loadImage(src) {
  return new Promise((resolve, reject) => {
    const image = new Image();
    image.onload = () => resolve(image);
    image.onerror = () => reject(new Error(`could not load ${src}`));
    image.src = src;
  });
}

// The presets of service/vaora/presets.py, from a breakdown's measured parts (when /reward has no
// `reward` field to ask for them): p(1 + r_P + r_C) and r_G, less what each ablation drops.
function combine(name, b) {
  const rG = b.r_grounding ?? b.grounding,
    p = b.p_success;
  const parts = {
    vaora: [1, 1, 1],
    "vaora-rg-rp": [1, 0, 1],
    "vaora-rg-rc": [0, 1, 1],
    "vaora-rg": [0, 0, 1],
    eg: [0, 0, 0],
  }[name];
  if (name === "binary") return [b.success ? 1 : 0, 0, b.success ? 1 : 0];
  if (!parts) return [null, null, null];
  const gated = p * (1 + parts[0] * b.placement + parts[1] * b.collision),
    grounding = parts[2] * rG;
  return [gated, grounding, gated + grounding];
}

class App {
  constructor() {
    this.panes = [];
    this.byId = (id) => document.getElementById(id);
  }

  async start() {
    try {
      this.config = await api("/viewer/config.json");
      this.byId("env").replaceChildren(
        ...this.config.envs.map((e) => el("option", { value: e, textContent: e })),
      );
      this.panes = ["a", "b"].map((name) => new Pane(this, name));
      this.byId("panes").append(...this.panes.map((p) => p.root));
      this.bind();
      this.ready();
      await this.restore(new URLSearchParams(location.hash.slice(1)));
    } catch (err) {
      this.byId("page-error").textContent = err.message;
    }
  }

  bind() {
    this.byId("env").addEventListener("change", () => this.guard(() => this.loadEnv(this.byId("env").value)));
    this.byId("split").addEventListener("change", () => this.guard(() => this.loadIds()));
    this.byId("template").addEventListener("change", () => this.filterIds());
    this.byId("picker").addEventListener("submit", (e) => {
      e.preventDefault();
      this.guard(() => this.loadTask(this.byId("env").value, this.byId("task").value.trim()));
    });
    this.byId("compare").addEventListener("change", () => {
      this.layout();
      this.save();
    });
  }

  async guard(fn) {
    this.byId("page-error").textContent = "";
    try {
      await fn();
    } catch (err) {
      this.byId("page-error").textContent = err.message;
    }
  }

  async ready() {
    const node = this.byId("ready");
    const r = await fetch("/readyz")
      .then((res) => res.json())
      .catch(() => null);
    if (!r) {
      node.textContent = "server: no answer";
      return;
    }
    const tasks = Object.entries(r.tasks || {})
      .map(([env, n]) => `${env} ${n} tasks`)
      .join(", ");
    node.textContent = r.ready
      ? `ready · ${r.workers.length} workers · ${tasks}`
      : `not ready: ${r.reasons.join("; ")}`;
  }

  async loadEnv(env, split = "") {
    this.byId("env").value = env;
    const list = await api(`/tasks?${new URLSearchParams({ env })}`);
    this.byId("split").replaceChildren(
      el("option", { value: "", textContent: "all" }),
      ...list.splits.map((s) => el("option", { value: s, textContent: s })),
    );
    this.byId("split").value = split;
    await this.loadIds();
  }

  async loadIds() {
    const env = this.byId("env").value,
      split = this.byId("split").value;
    const query = new URLSearchParams({ env });
    if (split) query.set("split", split);
    this.ids = (await api(`/tasks?${query}`)).task_ids;
    const templates = [...new Set(this.ids.filter((id) => id.includes(":")).map((id) => id.split(":")[0]))];
    const keep = this.byId("template").value;
    this.byId("template").replaceChildren(
      el("option", { value: "", textContent: "all" }),
      ...templates.map((t) => el("option", { value: t, textContent: t })),
    );
    this.byId("template").value = templates.includes(keep) ? keep : "";
    this.filterIds();
  }

  filterIds() {
    const template = this.byId("template").value;
    const ids = template ? this.ids.filter((id) => id.startsWith(`${template}:`)) : this.ids;
    this.byId("task-ids").replaceChildren(...ids.map((id) => el("option", { value: id })));
    this.byId("task-count").textContent = `${ids.length} tasks`;
  }

  async loadTask(env, taskId) {
    if (!taskId) throw new Error("task: give a task id (the list under the field has them)");
    if (env !== this.byId("env").value) await this.loadEnv(env);
    const task = await api(`/tasks/${encodeURIComponent(env)}/${encodeURIComponent(taskId)}`);
    this.task = task;
    this.byId("task").value = taskId;
    this.byId("description").textContent =
      `${task.task_id}: ${task.description || ""} · goal: ${task.goal.object1} ${task.goal.relation} ${task.goal.object2}`;
    await Promise.all(this.panes.map((p) => p.setTask(task)));
    this.save();
  }

  layout() {
    const compare = this.byId("compare").checked;
    this.panes[1].root.hidden = !compare;
    this.byId("panes").classList.toggle("compare", compare);
    this.compareTotals();
  }

  compareTotals() {
    // B − A for every numeric component both have
    const [a, b] = this.panes;
    const on = this.byId("compare").checked && a.breakdown && b.breakdown;
    for (const tr of b.root.querySelectorAll(".components tr[data-key]")) {
      const key = tr.dataset.key,
        td = $(tr, ".delta");
      const d = on && typeof a.breakdown[key] === "number" ? b.breakdown[key] - a.breakdown[key] : null;
      td.textContent = d === null ? "" : `${d > 0 ? "+" : ""}${fmt(d)}`;
      td.className = `delta${d > 0 ? " up" : d < 0 ? " down" : ""}`;
    }
  }

  save() {
    const state = new URLSearchParams();
    const put = (k, v) => {
      if (v) state.set(k, v);
    };
    put("env", this.byId("env").value);
    put("split", this.byId("split").value);
    put("template", this.byId("template").value);
    put("task", this.task && this.task.task_id);
    if (this.byId("compare").checked) state.set("compare", "1");
    for (const pane of this.panes)
      for (const [k, v] of Object.entries(pane.state())) put(`${pane.name}.${k}`, v);
    history.replaceState(null, "", `#${state}`);
    this.byId("permalink").href = location.href;
  }

  async restore(state) {
    const env = state.get("env") || this.config.envs[0];
    this.byId("template").value = "";
    await this.loadEnv(env, state.get("split") || "");
    if (state.get("template")) {
      this.byId("template").value = state.get("template");
      this.filterIds();
    }
    this.byId("compare").checked = state.get("compare") === "1";
    this.layout();
    const task = state.get("task");
    if (!task) {
      this.save();
      return;
    }
    await this.loadTask(env, task);
    for (const pane of this.panes) {
      const get = (k) => state.get(`${pane.name}.${k}`) || "";
      pane.restore({
        action: get("action"),
        tool: get("tool"),
        completion: get("completion"),
        outcome: get("outcome"),
        expert: get("expert"),
      });
      if (pane.state().completion) await pane.score();
      else if (pane.action) await pane.run();
      else pane.draw();
    }
    this.save();
  }
}

const app = new App();
window.vaoraViewer = app; // for the console and the page tests
app.start();
