"""The CLI's commands, one module each; `app.cli` only registers them."""
