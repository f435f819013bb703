/**
 * The paper's Figure 4 live: H per frame and H̄ per revolution, with the control signal beneath on a shared
 * time axis.
 */
import uPlot from "uplot";
import type { TraceColumns } from "../trace-buffer";
import { axis, colors, fitWidth, initialWidth } from "./common";

const HEIGHT_PX = 260;
const CONTROL_HEIGHT_PX = 110;
const SYNC_KEY = "gyre-live";
/** Frames further apart than this (an e-stop, a lost driver) are not joined by a line. */
const FRAME_GAP_S = 0.5;

/** Adds a gap wherever consecutive frames are more than FRAME_GAP_S apart. */
const timeGaps: uPlot.Series.GapsRefiner = (u, _seriesIdx, idx0, idx1, nullGaps) => {
  const ts = u.data[0];
  const gaps = nullGaps.slice();
  for (let i = idx0; i < idx1; i++) {
    if (ts[i + 1] - ts[i] > FRAME_GAP_S) {
      gaps.push([Math.round(u.valToPos(ts[i], "x", true)), Math.round(u.valToPos(ts[i + 1], "x", true))]);
    }
  }
  return gaps.sort((a, b) => a[0] - b[0]);
};

export class LiveTraceChart {
  private readonly heightChart: uPlot;
  private readonly controlChart: uPlot;
  private readonly unfit: (() => void)[];

  constructor(container: HTMLElement) {
    const top = document.createElement("div");
    const bottom = document.createElement("div");
    container.append(top, bottom);
    const width = initialWidth(container);
    const cursor: uPlot.Cursor = { sync: { key: SYNC_KEY }, drag: { x: false, y: false } };

    this.heightChart = new uPlot(
      {
        width,
        height: HEIGHT_PX,
        cursor,
        legend: { live: true },
        scales: { x: { time: false } },
        axes: [axis("t (s)"), axis("H (px)", { size: 50 })],
        series: [
          { label: "t (s)", value: (_u, v) => (v === null ? "—" : v.toFixed(2)) },
          {
            label: "H per frame",
            stroke: colors.h,
            width: 1,
            gaps: timeGaps,
            points: { show: false },
          },
          {
            label: "H̄ per revolution",
            stroke: colors.hBar,
            width: 2,
            spanGaps: true,
            paths: uPlot.paths.stepped!({ align: -1 }),
            points: { show: false },
          },
        ],
      },
      [[], [], []],
      top,
    );

    this.controlChart = new uPlot(
      {
        width,
        height: CONTROL_HEIGHT_PX,
        cursor,
        legend: { show: false },
        scales: { x: { time: false }, y: { range: [-0.15, 1.15] } },
        axes: [
          axis("t (s)"),
          axis("control", {
            size: 50,
            splits: () => [0, 1],
            values: (_u, splits) => splits.map((v) => (v === 1 ? "a1" : "a0")),
          }),
        ],
        series: [
          { label: "t (s)", value: (_u, v) => (v === null ? "—" : v.toFixed(2)) },
          {
            label: "control (a1 = 1)",
            stroke: colors.control,
            fill: "rgba(194, 65, 12, 0.12)",
            width: 1.5,
            gaps: timeGaps,
            paths: uPlot.paths.stepped!({ align: 1 }),
            points: { show: false },
          },
        ],
      },
      [[], []],
      bottom,
    );

    this.unfit = [
      fitWidth(this.heightChart, container, HEIGHT_PX),
      fitWidth(this.controlChart, container, CONTROL_HEIGHT_PX),
    ];
  }

  /** Shows the window [newest − windowSeconds, newest]. */
  update(columns: TraceColumns, windowSeconds: number): void {
    const latest = columns.t_s.length ? columns.t_s[columns.t_s.length - 1] : 0;
    const min = Math.max(0, latest - windowSeconds);
    const range = { min, max: min + windowSeconds };
    this.heightChart.batch(() => {
      this.heightChart.setData([columns.t_s, columns.h, columns.h_bar], false);
      this.heightChart.setScale("x", range);
      this.heightChart.setScale("y", yRange(columns));
    });
    this.controlChart.batch(() => {
      this.controlChart.setData([columns.t_s, columns.control], false);
      this.controlChart.setScale("x", range);
    });
  }

  destroy(): void {
    for (const stop of this.unfit) stop();
    this.heightChart.destroy();
    this.controlChart.destroy();
  }
}

function yRange(columns: TraceColumns): { min: number; max: number } {
  let max = 0;
  for (const v of columns.h) if (v !== null && v > max) max = v;
  for (const v of columns.h_bar) if (v !== null && v > max) max = v;
  return { min: 0, max: max > 0 ? Math.ceil(max * 1.1) : 1 };
}
