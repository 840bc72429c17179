// A pane's verdicts: each answer line against the outcome, and the totals of every preset.

import { $, COMPONENTS, SECTIONS, actionText, cell, el, fmt, numberCell } from "./util.js";

export class Verdicts {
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
