"""Every Python package folder is listed in pyproject.toml, so installs carry all of it."""

from __future__ import annotations

import re

ROOTS = {
    "runtime": "ultrafine.runtime",
    "blocks": "ultrafine.blocks",
    "drivers": "ultrafine.drivers",
    "tools": "ultrafine.tools",
    "graphs": "ultrafine.graphs",
}


def test_every_package_folder_is_declared(repo):
    text = (repo / "pyproject.toml").read_text()
    declared = set(
        re.findall(r'"(ultrafine\.[a-z_.]+)"', text.split("packages = [", 1)[1].split("]")[0])
    )
    found = set()
    for folder, name in ROOTS.items():
        for init in (repo / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(repo / folder).parts
            found.add(".".join((name, *rel)))
    assert found == declared
