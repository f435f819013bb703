/** The paper's Figure 3: R̄ = H̄ − αC̄ against α for each evaluated policy, its measured points marked. */
import uPlot from "uplot";
import { axis, colors, fitWidth, initialWidth, paddedRange } from "./common";

const HEIGHT_PX = 380;
const ALPHA_MAX = 2.5;

export interface PolicyPerformance {
  label: string;
  /** H̄ and C̄ measured over the policy's evaluation revolutions. */
  h_bar: number;
  c_bar: number;
  /** The evaluations: the α each was run with and its measured R̄. */
  measured: { alpha: number; r_bar: number }[];
}

export class PerformancePlot {
  private readonly chart: uPlot;
  private readonly unfit: () => void;
  private seriesCount = 0;
  private alphaMax = ALPHA_MAX;

  constructor(private readonly container: HTMLElement) {
    this.chart = new uPlot(
      {
        width: initialWidth(container),
        height: HEIGHT_PX,
        cursor: { drag: { x: false, y: false } },
        scales: { x: { time: false, range: (): uPlot.Range.MinMax => [0, this.alphaMax] } },
        axes: [axis("α (cost multiplier)"), axis("R̄ = H̄ − αC̄ (px)", { size: 50 })],
        series: [{ label: "α", value: (_u, v) => (v === null ? "—" : v.toFixed(2)) }],
      },
      [[]],
      container,
    );
    this.unfit = fitWidth(this.chart, container, HEIGHT_PX);
  }

  set(policies: PolicyPerformance[]): void {
    const alphas = alphaGrid(policies);
    this.alphaMax = Math.max(ALPHA_MAX, alphas[alphas.length - 1]);
    this.chart.batch(() => {
      for (; this.seriesCount > 0; this.seriesCount--) this.chart.delSeries(1);
      policies.forEach((policy, i) => {
        const colour = colors.series[i % colors.series.length];
        this.chart.addSeries(
          { label: policy.label, stroke: colour, width: 2, points: { show: false } },
          this.seriesCount + 1,
        );
        this.chart.addSeries(
          {
            label: `${policy.label} measured`,
            stroke: colour,
            fill: colour,
            paths: () => null,
            points: { show: true, size: 9, stroke: colour, fill: colour },
          },
          this.seriesCount + 2,
        );
        this.seriesCount += 2;
      });
      const data: uPlot.AlignedData = [alphas];
      for (const policy of policies) {
        data.push(alphas.map((alpha) => policy.h_bar - alpha * policy.c_bar));
        data.push(
          alphas.map((alpha) => policy.measured.find((m) => Math.abs(m.alpha - alpha) < 1e-9)?.r_bar ?? null),
        );
      }
      this.chart.setData(data, true);
      const [lo, hi] = paddedRange(data.slice(1).flat() as (number | null)[], 0.08);
      this.chart.setScale("y", { min: lo, max: hi });
    });
    this.container.dataset.policies = String(policies.length);
    this.container.dataset.measured = String(policies.reduce((n, p) => n + p.measured.length, 0));
  }

  destroy(): void {
    this.unfit();
    this.chart.destroy();
  }
}

/** The α where something is drawn: 0, ALPHA_MAX and every measured α (the lines are straight). */
function alphaGrid(policies: PolicyPerformance[]): number[] {
  const values = new Set<number>([0, ALPHA_MAX]);
  for (const policy of policies) for (const m of policy.measured) values.add(m.alpha);
  return [...values].sort((a, b) => a - b);
}
