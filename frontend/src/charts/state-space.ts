/**
 * H̄ against a second feature, one point per transition's start state (the action taken there: a0 'o', a1 '+'),
 * over a model's states drawn as regions coloured by the action its policy takes, with the states' borders.
 */
import uPlot from "uplot";
import type { ActionName, Regions } from "../types";
import { axis, fitWidth, initialWidth, paddedRange } from "./common";
import { actionSeries } from "./markers";

const HEIGHT_PX = 420;
const REGION_FILL: Record<ActionName, string> = {
  a0: "rgba(31, 95, 191, 0.16)",
  a1: "rgba(194, 65, 12, 0.16)",
};
const STATE_BORDER = "rgba(0, 0, 0, 0.35)";

/** A transition's start state and the action taken from it. */
export interface StatePoint {
  x: number;
  y: number;
  action: ActionName;
}

/** The plotted range of each axis. */
export interface Extent {
  x: [number, number];
  y: [number, number];
}

export class StateSpacePlot {
  private readonly chart: uPlot;
  private readonly unfit: () => void;
  private regions: Regions | null = null;
  private yLabel = "";
  /** The range of each axis drawn, which a model's regions are asked for. */
  extent: Extent = { x: [0, 1], y: [0, 1] };
  pointCount = 0;

  constructor(private readonly container: HTMLElement) {
    this.chart = new uPlot(
      {
        width: initialWidth(container),
        height: HEIGHT_PX,
        cursor: { drag: { x: false, y: false } },
        scales: {
          x: { time: false, range: () => this.extent.x },
          y: { range: () => this.extent.y },
        },
        axes: [axis("H̄ (px)"), axis("", { size: 50, label: () => this.yLabel })],
        series: [
          { label: "H̄", value: (_u, v) => (v === null ? "—" : v.toFixed(2)) },
          ...actionSeries("a0 taken (o)", "a1 taken (+)"),
        ],
        hooks: { drawClear: [(u) => this.drawRegions(u)] },
      },
      [[], [], []],
      container,
    );
    this.unfit = fitWidth(this.chart, container, HEIGHT_PX);
  }

  /** Plots `points` with `yLabel` on the y axis, over the extent they span (padded). */
  setPoints(points: StatePoint[], yLabel: string): void {
    const sorted = points.slice().sort((a, b) => a.x - b.x);
    this.yLabel = yLabel;
    this.extent = { x: paddedRange(sorted.map((p) => p.x)), y: paddedRange(sorted.map((p) => p.y)) };
    this.pointCount = sorted.length;
    this.container.dataset.points = String(sorted.length);
    this.chart.setData(
      [
        sorted.map((p) => p.x),
        sorted.map((p) => (p.action === "a0" ? p.y : null)),
        sorted.map((p) => (p.action === "a1" ? p.y : null)),
      ],
      true,
    );
  }

  /** Draws a model's regions under the points; null removes them. */
  setRegions(regions: Regions | null): void {
    this.regions = regions;
    const cells = regions ? regions.actions.flat() : [];
    this.container.dataset.regionCells = String(cells.length);
    this.container.dataset.regionA0 = String(cells.filter((a) => a === "a0").length);
    this.container.dataset.regionA1 = String(cells.filter((a) => a === "a1").length);
    this.container.dataset.regionStates = String(new Set(regions?.states.flat()).size);
    this.chart.redraw(false);
  }

  private drawRegions(u: uPlot): void {
    const regions = this.regions;
    if (!regions || regions.x.length < 2 || regions.y.length < 2) return;
    const xEdges = edges(regions.x).map((v) => u.valToPos(v, "x", true));
    const yEdges = edges(regions.y).map((v) => u.valToPos(v, "y", true));
    const { ctx } = u;
    const { left, top, width, height } = u.bbox;
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, width, height);
    ctx.clip();
    regions.actions.forEach((row, j) =>
      row.forEach((action, i) => {
        ctx.fillStyle = REGION_FILL[action];
        ctx.fillRect(xEdges[i], yEdges[j + 1], xEdges[i + 1] - xEdges[i], yEdges[j] - yEdges[j + 1]);
      }),
    );
    ctx.strokeStyle = STATE_BORDER;
    ctx.lineWidth = window.devicePixelRatio || 1;
    ctx.beginPath();
    const states = regions.states;
    states.forEach((row, j) =>
      row.forEach((state, i) => {
        if (i + 1 < row.length && row[i + 1] !== state) {
          ctx.moveTo(xEdges[i + 1], yEdges[j]);
          ctx.lineTo(xEdges[i + 1], yEdges[j + 1]);
        }
        if (j + 1 < states.length && states[j + 1][i] !== state) {
          ctx.moveTo(xEdges[i], yEdges[j + 1]);
          ctx.lineTo(xEdges[i + 1], yEdges[j + 1]);
        }
      }),
    );
    ctx.stroke();
    ctx.restore();
  }

  destroy(): void {
    this.unfit();
    this.chart.destroy();
  }
}

/** The edges of evenly spaced cells from their centres (n ≥ 2 centres, n + 1 edges). */
function edges(centres: number[]): number[] {
  const step = centres[1] - centres[0];
  return [...centres.map((c) => c - step / 2), centres[centres.length - 1] + step / 2];
}
