/** uPlot path builders that draw a series as markers: 'o' circles or '+' crosses (the paper's Figure 2). */
import type uPlot from "uplot";
import { colors } from "./common";

type Shape = "circle" | "plus";

/** The series of transitions by their action, as in Figure 2: a0 as 'o' circles, a1 as '+'. */
export function actionSeries(a0Label: string, a1Label: string): uPlot.Series[] {
  return [
    { label: a0Label, stroke: colors.a0, width: 1.2, paths: markers("circle", 3.2), points: { show: false } },
    { label: a1Label, stroke: colors.a1, width: 1.5, paths: markers("plus", 4), points: { show: false } },
  ];
}

export function markers(shape: Shape, radiusCssPx = 3.5): uPlot.Series.PathBuilder {
  return (u, seriesIdx, idx0, idx1) => {
    const xs = u.data[0];
    const ys = u.data[seriesIdx];
    const r = radiusCssPx * pixelRatio();
    const path = new Path2D();
    for (let i = idx0; i <= idx1; i++) {
      const x = xs[i];
      const y = ys[i];
      if (x === null || x === undefined || y === null || y === undefined) continue;
      const px = u.valToPos(x, "x", true);
      const py = u.valToPos(y, u.series[seriesIdx].scale ?? "y", true);
      if (shape === "circle") {
        path.moveTo(px + r, py);
        path.arc(px, py, r, 0, 2 * Math.PI);
      } else {
        path.moveTo(px - r, py);
        path.lineTo(px + r, py);
        path.moveTo(px, py - r);
        path.lineTo(px, py + r);
      }
    }
    return { stroke: path, fill: null };
  };
}

function pixelRatio(): number {
  return window.devicePixelRatio || 1;
}
