// A pane's placement: the ball placed with the pointer or the keys, or typed as an action.

import { $, R_DEFAULT, R_MIN, SIZE, actionText, area, clampR, fmt, parseNumbers } from "./util.js";

export class Placement {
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
}
