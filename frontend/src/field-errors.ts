/** A form's refusals shown by the field they name (a 422's `loc`), each under its input. */
import { h } from "./dom";

export class FieldErrors {
  private readonly slots = new Map<string, HTMLSpanElement>();

  /** Adds the error line of request field `name` to the end of `where` (its labelled field). */
  attach<T extends HTMLElement>(name: string, where: T): T {
    const slot = h("span", {
      class: "field-error",
      role: "alert",
      testid: `field-error-${name}`,
      hidden: true,
    });
    where.append(slot);
    this.slots.set(name, slot);
    return where;
  }

  /** Shows each message by its field (fields this form lacks are left to the error banner). */
  show(fields: ReadonlyMap<string, string>): void {
    this.clear();
    for (const [name, message] of fields) {
      const slot = this.slots.get(name);
      if (!slot) continue;
      slot.textContent = message;
      slot.hidden = false;
    }
  }

  clear(): void {
    for (const slot of this.slots.values()) {
      slot.textContent = "";
      slot.hidden = true;
    }
  }
}
