/** The sign-in box: asks for the operator or viewer token, and says why the last attempt was refused. */
import { h } from "./dom";

export class SignInBox {
  readonly element: HTMLElement;
  private readonly input: HTMLInputElement;
  private readonly error: HTMLElement;
  private readonly submit: HTMLButtonElement;

  constructor(signIn: (token: string) => Promise<void>) {
    this.input = h("input", {
      type: "password",
      name: "token",
      autocomplete: "current-password",
      required: true,
      size: 40,
      testid: "token-input",
      "aria-label": "token",
    });
    this.submit = h("button", { type: "submit", class: "primary", testid: "sign-in-submit" }, "Sign in");
    this.error = h("p", { class: "sign-in-error", role: "alert", testid: "sign-in-error", hidden: true });
    const form = h(
      "form",
      { class: "panel sign-in", testid: "sign-in" },
      h("h2", {}, "Sign in to Gyre"),
      h(
        "p",
        { class: "muted" },
        "Paste the operator or the viewer token. `gyre serve` prints a ready URL with the operator's " +
          "(…/?token=…); a viewer may watch and press e-stop, nothing else.",
      ),
      h("div", { class: "row" }, this.input, this.submit),
      this.error,
    );
    form.addEventListener("submit", async (event) => {
      event.preventDefault();
      this.submit.disabled = true;
      await signIn(this.input.value.trim());
      this.submit.disabled = false;
    });
    this.element = h("div", { class: "sign-in-box", hidden: true }, form);
  }

  show(message: string | null): void {
    this.error.hidden = message === null;
    this.error.textContent = message ?? "";
    this.input.value = "";
    this.element.hidden = false;
    this.input.focus();
  }

  hide(): void {
    this.element.hidden = true;
  }
}
