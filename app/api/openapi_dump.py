"""Print the app's OpenAPI schema as JSON without serving it (the UI's types are generated from it).

`python -m app.api.openapi_dump` builds the app but never enters its lifespan, so no rig,
database or fit worker starts; `make api-types` pipes it into openapi-typescript.
"""

from __future__ import annotations

import json
import sys

from app.main import create_app


def main() -> None:
    json.dump(create_app().openapi(), sys.stdout, indent=2)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
