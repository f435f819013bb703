/**
 * The paper's Figure 2: H̄ before against H̄ after per transition, a0 as 'o', a1 as '+', the diagonal, and a
 * model's states.
 */
import uPlot from "uplot";
import type { Transition } from "../types";
import { axis, colors, fitWidth, initialWidth, paddedRange } from "./common";
import { actionSeries } from "./markers";

const HEIGHT_PX = 460;

/** A model's states on the H̄ axis: sorted centres and the boundaries halfway between them. */
export interface StateGrid {
  centres: number[];
  boundaries: number[];
}

export function stateGrid(centres: number[]): StateGrid {
  const sorted = centres.slice().sort((a, b) => a - b);
  const boundaries = sorted.slice(1).map((c, i) => (sorted[i] + c) / 2);
  return { centres: sorted, boundaries };
}

export class TransitionPlot {
  private readonly chart: uPlot;
  private readonly unfit: () => void;
  private grid: StateGrid | null = null;
  private transitions: Transition[] = [];
  private range: [number, number] = [0, 1];

  constructor(private readonly container: HTMLElement) {
    const scaleRange = (): uPlot.Range.MinMax => this.range;
    this.chart = new uPlot(
      {
        width: initialWidth(container),
        height: HEIGHT_PX,
        cursor: { drag: { x: false, y: false } },
        scales: { x: { time: false, range: scaleRange }, y: { range: scaleRange } },
        axes: [axis("H̄ before (px)"), axis("H̄ after (px)", { size: 50 })],
        series: [
          { label: "H̄ before", value: (_u, v) => (v === null ? "—" : v.toFixed(2)) },
          ...actionSeries("a0 (o)", "a1 (+)"),
          { label: "H̄ after = H̄ before", stroke: colors.diagonal, width: 1, points: { show: false } },
        ],
        hooks: { draw: [(u) => this.drawStates(u)] },
      },
      [[], [], [], []],
      container,
    );
    this.unfit = fitWidth(this.chart, container, HEIGHT_PX);
  }

  /** Plots the valid transitions among `transitions`; returns how many points it drew. */
  setTransitions(transitions: Transition[]): number {
    this.transitions = transitions;
    const valid = transitions
      .flatMap((t) =>
        t.valid && isFiniteNumber(t.start_h_bar) && isFiniteNumber(t.h_bar)
          ? [{ before: t.start_h_bar, after: t.h_bar, action: t.action }]
          : [],
      )
      .sort((a, b) => a.before - b.before);
    const xs = valid.map((t) => t.before);
    const a0 = valid.map((t) => (t.action === "a0" ? t.after : null));
    const a1 = valid.map((t) => (t.action === "a1" ? t.after : null));
    const [lo, hi] = paddedRange([...xs, ...valid.map((t) => t.after), ...(this.grid?.centres ?? [])]);
    this.range = [Math.min(0, lo), hi];
    const diagonalX = [this.range[0], ...xs, this.range[1]];
    const data: uPlot.AlignedData = [diagonalX, [null, ...a0, null], [null, ...a1, null], diagonalX];
    this.chart.setData(data, true);
    this.container.dataset.points = String(valid.length);
    this.container.dataset.pointsA0 = String(a0.filter((v) => v !== null).length);
    this.container.dataset.pointsA1 = String(a1.filter((v) => v !== null).length);
    return valid.length;
  }

  /** Draws a model's state boundaries and centres over the points; null removes them. */
  setStates(grid: StateGrid | null): void {
    this.grid = grid;
    this.container.dataset.states = grid ? String(grid.centres.length) : "0";
    this.setTransitions(this.transitions);
  }

  private drawStates(u: uPlot): void {
    if (!this.grid) return;
    const { ctx } = u;
    const { left, top, width, height } = u.bbox;
    const ratio = window.devicePixelRatio || 1;
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, width, height);
    ctx.clip();
    ctx.strokeStyle = colors.boundary;
    ctx.lineWidth = ratio;
    ctx.setLineDash([5 * ratio, 4 * ratio]);
    for (const boundary of this.grid.boundaries) {
      const x = u.valToPos(boundary, "x", true);
      const y = u.valToPos(boundary, "y", true);
      ctx.beginPath();
      ctx.moveTo(x, top);
      ctx.lineTo(x, top + height);
      ctx.moveTo(left, y);
      ctx.lineTo(left + width, y);
      ctx.stroke();
    }
    ctx.setLineDash([]);
    ctx.fillStyle = colors.centre;
    const r = 4.5 * ratio;
    for (const centre of this.grid.centres) {
      const x = u.valToPos(centre, "x", true);
      const y = u.valToPos(centre, "y", true);
      ctx.beginPath();
      ctx.moveTo(x, y - r);
      ctx.lineTo(x + r, y);
      ctx.lineTo(x, y + r);
      ctx.lineTo(x - r, y);
      ctx.closePath();
      ctx.fill();
    }
    ctx.restore();
  }

  destroy(): void {
    this.unfit();
    this.chart.destroy();
  }
}

function isFiniteNumber(value: number | null): value is number {
  return value !== null && Number.isFinite(value);
}
