// A pane's canvas: the scene or the current frame, the ball, the event marks and the highlighted region.

import { $, EVENT, HIGHLIGHT, PROPOSAL, SCALE, SIZE } from "./util.js";

export class Drawing {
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
