"""The files a run's stack parameters name, kept in its trace so the trace replays anywhere.

A twin trace's run metadata (`loc_twin.run`) holds the stack's parameters with their file
parameters (FILE_PARAMS at any depth: `params_file`, `landmarks`,
text_mcl's `amcl.params_file`) as absolute paths on the recording machine, and under
PARAM_FILES each such path's text as the run read it. Replay (`local_params`) loads a
path from the trace's copy, written to a temporary folder under the file's own name, when
the path is missing on this machine or holds another text (the copy is what the run
read: it reproduces the run); a missing path the trace has no copy of (a trace from
before PARAM_FILES) is a TraceError naming the parameter and the path and saying how to
give the parameters. The loaders (stack/amcl/params.py, stack/text/landmark_map.py) take
paths only, so the copy goes through a file.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

from .reader import TraceError
from .recorder import RUN_METADATA

FILE_PARAMS = ("params_file", "landmarks")  # stack parameters that name a file (the loader resolves them too)

PARAM_FILES = "param_files"  # run metadata key: {absolute path: text} of the files the parameters name


def file_params(params, prefix: str = "") -> Iterator[tuple[str, str]]:
    """(dotted name, path) of each file parameter in `params`, at any depth ('amcl.params_file')."""
    if not isinstance(params, dict):
        return
    for key, value in params.items():
        if isinstance(value, dict):
            yield from file_params(value, f"{prefix}{key}.")
        elif key in FILE_PARAMS and isinstance(value, str) and value:
            yield f"{prefix}{key}", value


def absolute_files(params):
    """`params` with the files they name (FILE_PARAMS) as absolute paths, so a trace's
    stored parameters load from any working directory."""
    if not isinstance(params, dict):
        return params
    return {k: absolute_files(v) if isinstance(v, dict)
            else os.path.abspath(v) if k in FILE_PARAMS and isinstance(v, str) and v else v
            for k, v in params.items()}


def stored_files(params) -> dict[str, str]:
    """{path: text} of the files `params` name, as the run metadata's PARAM_FILES. A file
    that cannot be read as text is left out (the stack could not have loaded it either)."""
    out = {}
    for _, path in file_params(params):
        try:
            out[path] = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            pass
    return out


def trace_copies(meta: dict, trace) -> dict[str, str]:
    """The run metadata's PARAM_FILES ({} in a trace from before it), checked."""
    files = meta.get(PARAM_FILES, {})
    if not isinstance(files, dict):
        raise TraceError(f"{trace}: run metadata {RUN_METADATA} field '{PARAM_FILES}': must map each file path to "
                         f"its text (a JSON object), got a JSON {_json_type(files)}")
    for path, text in files.items():
        if not isinstance(text, str):
            raise TraceError(f"{trace}: run metadata {RUN_METADATA} field '{PARAM_FILES}[{path!r}]': must be the "
                             f"file's text (a JSON string), got a JSON {_json_type(text)}")
    return files


def local_params(params, meta: dict, trace, folder: Path) -> tuple[object, list[str], dict[str, str]]:
    """The recorded `params` with each file they name loadable on this machine: (params to
    load, notes for the replay's report, {recorded path: the text used}). `folder` (a
    temporary folder the caller keeps until the stack is built) receives the copies."""
    copies = trace_copies(meta, trace)
    notes: list[str] = []
    texts: dict[str, str] = {}
    moved: dict[str, str] = {}
    for name, path in file_params(params):
        here = _text(path)
        copy = copies.get(path)
        if copy is None:
            if here is None:
                raise TraceError(
                    f"{trace}: the recorded run's parameter {name} names {path}, which cannot be read on this machine, "
                    f"and the trace holds no copy of it (a trace recorded before the copies, run metadata "
                    f"{RUN_METADATA} field '{PARAM_FILES}'); give the parameters: --params FILE.yaml (a nav2 "
                    "parameter file) or --params JSON (e.g. with the path of a copy of the file), with --method")
            texts[path] = here
            continue
        texts[path] = copy
        if here == copy:
            continue
        if path not in moved:
            target = folder / str(len(moved)) / (Path(path).name or "file")
            target.parent.mkdir(parents=True)
            target.write_text(copy, encoding="utf-8")
            moved[path] = str(target)
        notes.append(f"{name}: from the trace's copy ({path} " + ("cannot be read on this machine)" if here is None else
                                                                 "on this machine has another text)"))
    return _replaced(params, moved), notes, texts


def _text(path: str) -> str | None:
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None


def _replaced(params, moved: dict[str, str]):
    if not moved or not isinstance(params, dict):
        return params
    return {k: _replaced(v, moved) if isinstance(v, dict)
            else moved.get(v, v) if k in FILE_PARAMS and isinstance(v, str) else v
            for k, v in params.items()}


def _json_type(value) -> str:
    return {dict: "object", list: "array", str: "string", bool: "boolean", type(None): "null"}.get(
        type(value), "number")
