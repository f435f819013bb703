/** Colours, axis defaults and sizing shared by every uPlot chart. */
import uPlot from "uplot";

export const colors = {
  h: "#7a8ca3",
  hBar: "#1f5fbf",
  control: "#c2410c",
  a0: "#1f5fbf",
  a1: "#c2410c",
  diagonal: "#555",
  boundary: "rgba(22, 120, 60, 0.55)",
  centre: "#16783c",
  grid: "rgba(0,0,0,0.07)",
  series: ["#1f5fbf", "#c2410c", "#16783c", "#7c3aed", "#b45309", "#0e7490", "#be185d", "#4d7c0f"],
};

export function axis(label: string, extra: Partial<uPlot.Axis> = {}): uPlot.Axis {
  return {
    label,
    stroke: "#333",
    grid: { stroke: colors.grid, width: 1 },
    ticks: { stroke: colors.grid, width: 1 },
    labelSize: 20,
    font: "11px system-ui, sans-serif",
    labelFont: "12px system-ui, sans-serif",
    ...extra,
  };
}

/** Keeps a chart as wide as its container (height fixed), resizing it without re-creating it. */
export function fitWidth(chart: uPlot, container: HTMLElement, height: number): () => void {
  const observer = new ResizeObserver(() => {
    const width = Math.max(200, Math.floor(container.clientWidth));
    if (width !== chart.width) chart.setSize({ width, height });
  });
  observer.observe(container);
  return () => observer.disconnect();
}

export function initialWidth(container: HTMLElement): number {
  return Math.max(200, Math.floor(container.clientWidth || 600));
}

/** Range [min, max] of finite values, padded by `pad` of the span (or ±1 if flat or empty). */
export function paddedRange(values: Iterable<number | null>, pad = 0.05): [number, number] {
  let min = Infinity;
  let max = -Infinity;
  for (const value of values) {
    if (value === null || !Number.isFinite(value)) continue;
    if (value < min) min = value;
    if (value > max) max = value;
  }
  if (min === Infinity) return [0, 1];
  const span = max - min || Math.abs(max) || 1;
  return [min - span * pad, max + span * pad];
}
