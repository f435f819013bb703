"""The wheel's build step that pyproject.toml cannot say: the built UI and the example files,
which live outside the package in the checkout, are copied into it (app/ui, app/examples)."""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
UI = ROOT / "frontend" / "dist"
EXAMPLES = ROOT / "examples"


class BuildWithUi(build_py):
    """build_py, then frontend/dist → app/ui and examples/*.toml → app/examples."""

    def run(self) -> None:
        super().run()
        if self.editable_mode:  # an editable install finds them in the checkout
            return
        if not (UI / "index.html").is_file():
            raise SystemExit(
                "the wheel needs the built UI and frontend/dist has none: run `make wheel` "
                "(or `cd frontend && npm ci && npm run build` first)"
            )
        package = Path(self.build_lib) / "app"
        shutil.copytree(UI, package / "ui", dirs_exist_ok=True)
        (package / "examples").mkdir(exist_ok=True)
        for example in sorted(EXAMPLES.glob("*.toml")):
            shutil.copy2(example, package / "examples" / example.name)


setup(cmdclass={"build_py": BuildWithUi})
