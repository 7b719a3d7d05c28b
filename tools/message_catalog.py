"""``ultrafine messages``: every message type that ultrafine sends, with its version and each
field's dtype, shape, unit and meaning (text, ``--json``, or ``--markdown``: docs/messages.md).
"""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil

from ultrafine.runtime.message_schema import as_markdown, as_text, catalog
from ultrafine.runtime.messages import Message, known_message_types


def our_message_types() -> dict[str, type[Message]]:
    """The message classes of the runtime and of ``ultrafine.blocks.messages``, by type."""
    package = importlib.import_module("ultrafine.blocks.messages")
    for info in pkgutil.iter_modules(package.__path__, prefix=package.__name__ + "."):
        importlib.import_module(info.name)
    return {
        name: cls
        for name, cls in known_message_types().items()
        if cls.__module__.startswith("ultrafine.")
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ultrafine messages", description=__doc__)
    form = parser.add_mutually_exclusive_group()
    form.add_argument("--json", action="store_true", help="a JSON list of the schemas")
    form.add_argument("--markdown", action="store_true", help="docs/messages.md")
    args = parser.parse_args(argv)
    schemas = catalog(our_message_types())
    if args.json:
        print(json.dumps(schemas, indent=2))
    else:
        print(as_markdown(schemas) if args.markdown else as_text(schemas), end="")
    return 0
