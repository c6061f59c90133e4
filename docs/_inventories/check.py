"""Check every line of ``_inventories/*.txt`` against the project's published ``objects.inv``.

Needs network access (the docs build itself does not). Run from anywhere::

    python docs/_inventories/check.py

Prints each name whose role or page differs from the project's own inventory, and exits 1 if any does.
"""

import re
import sys
import urllib.request
import zlib
from pathlib import Path

HERE = Path(__file__).resolve().parent
LINE = re.compile(r"(?x)(.+?)\s+(\S+:\S+)\s+(-?\d+)\s+?(\S*)\s+(.*)")


def published(url: str) -> dict[tuple[str, str], str]:
    with urllib.request.urlopen(url.rstrip("/") + "/objects.inv", timeout=60) as response:
        data = response.read()
    _, _, rest = data.partition(b"\n")
    for _ in range(3):
        _, _, rest = rest.partition(b"\n")
    entries = {}
    for line in zlib.decompress(rest).decode("utf-8").splitlines():
        m = LINE.match(line.rstrip())
        if m:
            name, role, _, uri, _ = m.groups()
            entries[(name, role)] = uri.replace("$", name) if uri.endswith("$") else uri
    return entries


def main() -> int:
    bad = 0
    for source in sorted(HERE.glob("*.txt")):
        lines = source.read_text(encoding="utf-8").splitlines()
        header = dict(line[1:].split(None, 1) for line in lines if line.startswith("@"))
        theirs = published(header["url"])
        for line in lines:
            if not line.strip() or line.startswith(("@", "#")):
                continue
            name, role, uri = line.split()
            ours = uri if "#" in uri else f"{uri}#{name}"
            if theirs.get((name, role)) != ours:
                bad += 1
                print(f"{source.name}: {name} {role}: ours {ours}, theirs {theirs.get((name, role))}")
    print("all entries match" if not bad else f"{bad} entries differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
