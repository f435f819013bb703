/** A transition matrix P[s][s'] as a heat map: one cell per (from, to) state, darker = more probable. */
import { h } from "../dom";

/**
 * Builds the heat map of `matrix` (rows: from state, columns: to state, values in [0, 1]) with
 * `counts` the transitions behind each row, `labels` naming the states in row order.
 */
export function heatmap(
  matrix: number[][],
  counts: number[][],
  labels: string[],
  title: string,
): HTMLElement {
  const showValues = matrix.length <= 12;
  const header = h(
    "tr",
    {},
    h("th", { class: "corner" }, "s \\ s′"),
    ...labels.map((label) => h("th", {}, label)),
  );
  const rows = matrix.map((row, i) => {
    const total = counts[i].reduce((a, b) => a + b, 0);
    return h(
      "tr",
      {},
      h("th", {}, labels[i]),
      ...row.map((p, j) =>
        h(
          "td",
          {
            class: total === 0 ? "cell empty" : "cell",
            style: `background:${cellColour(total === 0 ? 0 : p)};color:${p > 0.55 ? "#fff" : "#222"}`,
            title: `P(s′=${labels[j]} | s=${labels[i]}) = ${p.toFixed(3)} (${counts[i][j]} of ${total})`,
          },
          showValues && p > 0 ? p.toFixed(2).replace(/^0/, "") : "",
        ),
      ),
    );
  });
  return h(
    "figure",
    { class: "heatmap" },
    h("figcaption", {}, title),
    h("table", {}, h("thead", {}, header), h("tbody", {}, ...rows)),
  );
}

function cellColour(p: number): string {
  const clamped = Math.max(0, Math.min(1, p));
  const lightness = 97 - clamped * 62;
  return `hsl(214 70% ${lightness.toFixed(1)}%)`;
}
