"""Bring the public flight logs of ``scripts/real_logs.json`` to a folder, checked by sha256.

    python scripts/fetch_real_logs.py [--out /work/data/real] [--from DIR] [--manifest FILE]

Without ``--from`` each file is downloaded from its raw GitHub URL at the manifest's commit
(this needs the internet; where it is out of reach the script says so and exits 1). With
``--from DIR`` the files are taken from ``DIR`` instead (looked up by their base name), for a
machine that has them already. Either way a file is kept only if its sha256 is the manifest's;
files already in ``--out`` with the right sha256 are left alone. None of these files is
committed to the project: several have no licence that allows it (see the manifest).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

MANIFEST = Path(__file__).with_name("real_logs.json")
DEFAULT_OUT = Path("/work/data/real")
TIMEOUT_S = 30.0


def raw_url(entry: dict) -> str:
    """The raw GitHub URL of a manifest entry's file at its commit."""
    path = urllib.parse.quote(entry["path"])
    return f"https://raw.githubusercontent.com/{entry['repo']}/{entry['commit']}/{path}"


def local_name(entry: dict) -> str:
    """The file's name in the output folder (its base name in the repository)."""
    return Path(entry["path"]).name


def sha256_of(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def load_manifest(path: Path = MANIFEST) -> list[dict]:
    """The manifest's entries; ``ValueError`` naming a missing field or a repeated name."""
    entries = json.loads(Path(path).read_text(encoding="utf-8"))["logs"]
    seen: set[str] = set()
    for e in entries:
        for key in ("name", "repo", "commit", "path", "sha256", "licence", "shape", "reader",
                    "orbit"):
            if key not in e:
                raise ValueError(f"{path}: entry {e.get('name', '?')!r} has no {key!r}")
        if local_name(e) in seen:
            raise ValueError(f"{path}: two entries are saved as {local_name(e)!r}")
        seen.add(local_name(e))
    return entries


def fetch_one(entry: dict, out: Path, source: Path | None) -> str:
    """Bring one file to ``out``; returns what was done, raises ``RuntimeError`` if it fails."""
    target = out / local_name(entry)
    if target.is_file() and sha256_of(target.read_bytes()) == entry["sha256"]:
        return "present"
    if source is not None:
        src = source / local_name(entry)
        if not src.is_file():
            raise RuntimeError(f"{entry['name']}: {src} not found")
        data = src.read_bytes()
        how = f"copied from {src}"
    else:
        url = raw_url(entry)
        try:
            with urllib.request.urlopen(url, timeout=TIMEOUT_S) as response:
                data = response.read()
        except (urllib.error.URLError, TimeoutError, OSError) as exc:
            reason = getattr(exc, "reason", exc)
            raise RuntimeError(f"{entry['name']}: cannot download {url} ({reason}); without "
                               "the internet, pass --from DIR with the files") from None
        how = f"downloaded from {url}"
    got = sha256_of(data)
    if got != entry["sha256"]:
        raise RuntimeError(f"{entry['name']}: sha256 {got} is not the manifest's "
                           f"{entry['sha256']} ({how}); not saved")
    target.write_bytes(data)
    return how


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="folder to put the files in")
    ap.add_argument("--from", dest="source", type=Path, default=None, metavar="DIR",
                    help="take the files from DIR instead of downloading them")
    ap.add_argument("--manifest", type=Path, default=MANIFEST)
    args = ap.parse_args(argv)
    if args.source is not None and not args.source.is_dir():
        print(f"error: --from {args.source}: not a folder", file=sys.stderr)
        return 2
    entries = load_manifest(args.manifest)
    args.out.mkdir(parents=True, exist_ok=True)
    failed = 0
    for entry in entries:
        try:
            print(f"{entry['name']}: {fetch_one(entry, args.out, args.source)}")
        except RuntimeError as exc:
            failed += 1
            print(f"error: {exc}", file=sys.stderr)
    print(f"{len(entries) - failed} of {len(entries)} files in {args.out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
