/** Number, date and parameter formatting shared by the views. */

export function num(value: number | null | undefined, digits = 2): string {
  if (value === null || value === undefined || Number.isNaN(value)) return "—";
  return value.toFixed(digits);
}

/** A model's θ: a number, "∞" (a1 in every state), or "—" when its policy is no single threshold. */
export function theta(value: number | null, isInfinite: boolean): string {
  if (value !== null) return value.toFixed(2);
  return isInfinite ? "∞" : "—";
}

/** One seed's θ: the server sends null for ±∞ and for a policy that is not a threshold. */
export function seedTheta(fit: { theta: number | null; is_threshold: boolean; policy: number[] }): string {
  if (fit.theta !== null) return fit.theta.toFixed(2);
  if (fit.is_threshold && fit.policy.every((action) => action === 1)) return "∞";
  if (fit.is_threshold && fit.policy.every((action) => action === 0)) return "−∞";
  return "—";
}

export function date(iso: string | null): string {
  if (!iso) return "—";
  const parsed = new Date(iso);
  if (Number.isNaN(parsed.getTime())) return iso;
  return parsed.toLocaleString(undefined, {
    month: "short",
    day: "numeric",
    hour: "2-digit",
    minute: "2-digit",
    second: "2-digit",
  });
}

/** A run's or policy's parameters as `key=value` pairs (lists and keys in `omit` left out). */
export function params(
  values: Record<string, unknown>,
  omit: string[] = ["schedule", "theta_is_infinite"],
): string {
  return Object.entries(values)
    .filter(
      ([key, value]) => !omit.includes(key) && value !== null && value !== undefined && !Array.isArray(value),
    )
    .map(([key, value]) => `${key}=${typeof value === "number" ? +value.toFixed(3) : String(value)}`)
    .join(" ");
}

export function revolutions(done: number, planned: number | null): string {
  return planned === null ? `${done}` : `${done} / ${planned}`;
}
