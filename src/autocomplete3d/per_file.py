"""Work through many files, one result per file in input order, a bad file never stopping
the others.

A result is a dict ``{"file": path, ...}``; a file that cannot be used (``ValueError``, which
includes :class:`~autocomplete3d.logs.LogError`) gives ``{"file": path, "error": message}``
instead, the message on one line. A result may also carry :data:`TABLE_ONLY` fields for a
person reading a table (why there is no answer, or why it is not to be trusted);
:func:`json_fields` is the result without them, the JSON line's contract. ``predict`` and
``complete`` are built on these.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from functools import partial
from typing import Any


def error_message(exc: Exception) -> str:
    """``exc``'s message on one line (its class name if it has none)."""
    return " ".join(str(exc).split()) or exc.__class__.__name__


#: Fields of a result that a table shows and its JSON line leaves out.
TABLE_ONLY = ("reason", "abstention")


def json_fields(result: dict) -> dict:
    """The fields of a result's JSON line: all but :data:`TABLE_ONLY`."""
    return {k: v for k, v in result.items() if k not in TABLE_ONLY}


def results_per_file(paths: Sequence[str], handle: Callable[[str], dict]) -> Iterator[dict]:
    """``{"file": path, **handle(path)}`` of every path, in order, each as soon as it is done."""
    for path in paths:
        try:
            yield {"file": path, **handle(path)}
        except ValueError as exc:
            yield {"file": path, "error": error_message(exc)}


def results_per_chunk(
    paths: Sequence[str],
    load: Callable[[str], Any],
    handle_many: Callable[[list], list[dict]],
    *,
    chunk: int = 256,
    workers: int = 1,
    least: int = 1,
) -> Iterator[dict]:
    """:func:`results_per_file` for work that is cheaper in batches: ``load(path)`` each file
    and ``handle_many(loaded) -> dicts`` once per chunk of at most ``chunk`` files (in
    ``workers`` forked processes when there are several chunks of at least ``least`` files:
    :func:`~autocomplete3d.workers.split`), yielding each chunk's results in input order as
    soon as it and those before it are done."""
    from autocomplete3d.workers import map_in_order, split

    chunks = [list(paths[a:b]) for a, b in split(len(paths), workers, most=chunk, least=least)]
    for results in map_in_order(partial(run_chunk, load, handle_many), chunks, workers):
        yield from results


def run_chunk(
    load: Callable[[str], Any], handle_many: Callable[[list], list[dict]], paths: list[str]
) -> list[dict]:
    """The result of every file of a chunk, in order: ``load(path)`` each (a ``ValueError``
    makes that file's error), ``handle_many(loaded) -> dicts`` once for all the others, and
    if that raises ``ValueError``, once per file to find the culprit and still give the rest."""
    loaded: list = []
    results: list[dict | None] = []
    for path in paths:
        try:
            loaded.append(load(path))
            results.append(None)
        except ValueError as exc:
            results.append({"file": path, "error": error_message(exc)})
    try:
        done = iter(handle_many(loaded) if loaded else [])
    except ValueError:  # one of them: find it, and still give the others
        done = iter(_one_by_one(loaded, handle_many))
    return [
        {"file": path, **next(done)} if result is None else result
        for path, result in zip(paths, results, strict=True)
    ]


def _one_by_one(loaded: list, handle_many: Callable[[list], list[dict]]) -> list[dict]:
    out = []
    for item in loaded:
        try:
            out.extend(handle_many([item]))
        except ValueError as exc:
            out.append({"error": error_message(exc)})
    return out
