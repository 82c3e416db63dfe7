"""``ductam_logs.load``: a trial directory, a ``trial.toml`` or a bare log file to a Trial."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from ductam_logs.errors import ParseError
from ductam_logs.forking import may_fork
from ductam_logs.model.manifest import MANIFEST_NAME, Manifest, SourceEntry, read_manifest
from ductam_logs.model.schema import StreamKind
from ductam_logs.model.segments import merge_segments
from ductam_logs.model.trial import Mode, SourceData, Trial, TrialMeta
from ductam_logs.parsers.base import ParseOptions
from ductam_logs.parsers.registry import check_readable, detect, get_parser

__all__ = ["check_confined", "find_manifest", "load", "load_source", "mode_from_events"]


def find_manifest(path: Path) -> Path | None:
    """The manifest ``path`` names: itself if a ``.toml``, ``DIR/trial.toml``, else None."""
    if path.is_file() and path.suffix.lower() == ".toml":
        return path
    if path.is_dir() and (path / MANIFEST_NAME).is_file():
        return path / MANIFEST_NAME
    return None


def load_source(path: Path, options: ParseOptions | None = None,
                format: str | None = None) -> SourceData:
    """Parse one file (or bag directory) with the named or detected parser."""
    if not path.exists():
        raise ParseError(path, "no such file or directory")
    check_readable(path)
    if not format and path.is_dir() and not any(p.is_file() for p in path.rglob("*")):
        raise ParseError(path, f"no log files in {path}")
    parser = get_parser(format) if format else detect(path)
    return parser.parse(path, options or ParseOptions())


def _options(entry: SourceEntry, manifest: Manifest) -> ParseOptions:
    return ParseOptions(
        source_id=entry.id, role=entry.role, frame=entry.frame, bodies=entry.bodies,
        topics=entry.topics, vehicle=manifest.vehicle, use_header_stamp=entry.use_header_stamp,
        rotation=entry.rotation, clock_offset_s=entry.clock_offset_s,
    )


def mode_from_events(sources: list[SourceData]) -> Mode:
    """DUCT / QUAD when every logged mode event says so, MIXED when both occur, else UNKNOWN."""
    seen: set[str] = set()
    for data in sources:
        for s in data.streams:
            if s.kind is StreamKind.EVENTS and s.samples:
                kinds = s.data["kind"].to_numpy(dtype=object)
                texts = s.data["text"].to_numpy(dtype=object)
                seen.update(str(v) for v in texts[kinds == "mode"])
    modes = seen & {Mode.DUCT.value, Mode.QUAD.value}
    if len(modes) == 2:
        return Mode.MIXED
    if len(modes) == 1:
        return Mode(modes.pop())
    return Mode.UNKNOWN


def _unique_ids(sources: list[SourceData]) -> None:
    ids = [s.info.id for s in sources]
    dupes = {i for i in ids if ids.count(i) > 1}
    if dupes:
        raise ParseError(sources[0].info.path,
                         f"source ids {sorted(dupes)} appear twice; give each [[sources]] an id")


def _assemble(meta: TrialMeta, sources: list[SourceData]) -> Trial:
    _unique_ids(sources)
    return Trial(
        meta=meta,
        sources=tuple(s.info for s in sources),
        streams=tuple(st for s in sources for st in s.streams),
        issues=tuple(i for s in sources for i in s.issues),
        segments=merge_segments([s.segments for s in sources]),
        parameters=tuple(s.parameters for s in sources if s.parameters is not None),
    )


def check_confined(manifest: Path, source: Path,
                   allow_roots: Sequence[str | os.PathLike[str]] = ()) -> None:
    """Refuse a manifest source outside the trial directory and outside every allowed root.

    The rule (docs/manifest.md, "Where sources may be"): a source named by a ``trial.toml``
    must resolve (``..``, absolute paths and symbolic links followed) to a path inside the
    directory of that ``trial.toml``, or inside one of ``allow_roots`` (``--allow-root DIR``
    on the command line). A manifest from elsewhere cannot make the tool read, and quote into
    its reports, ``/etc/shadow`` or another user's files.

    Raises:
        ParseError: naming the manifest, the source as written and the trial directory.
    """
    target = source.resolve()
    roots = [manifest.parent.resolve(), *(Path(r).resolve() for r in allow_roots)]
    if any(target == r or r in target.parents for r in roots):
        return
    raise ParseError(manifest, f"source {str(source)!r} is outside the trial directory "
                     f"{str(roots[0])!r}; allow its root with --allow-root DIR")


def _parse_sources(manifest: Manifest, jobs: int) -> list[SourceData]:
    """The manifest's sources parsed in order; with ``jobs`` > 1 and several sources, the
    second and later ones in ``jobs - 1`` forked worker processes while this process parses
    the first (serially where ``fork`` is not available or threads are running)."""
    import multiprocessing as mp

    entries = [(e.path, _options(e, manifest), e.format) for e in manifest.sources]
    if jobs < 2 or len(entries) < 2 or not may_fork():
        return [load_source(*entry) for entry in entries]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=min(jobs - 1, len(entries) - 1),
                             mp_context=mp.get_context("fork")) as pool:
        rest = [pool.submit(load_source, *entry) for entry in entries[1:]]
        first = load_source(*entries[0])
        return [first, *(f.result() for f in rest)]


def load(path: str | os.PathLike[str], *, options: ParseOptions | None = None,
         format: str | None = None,
         allow_roots: Sequence[str | os.PathLike[str]] = (), jobs: int = 1) -> Trial:
    """Load one trial.

    Args:
        path: a directory holding ``trial.toml``, a ``trial.toml`` file, or a bare log file
            (or ROS 2 bag directory), which becomes a trial of one source.
        options: parse options for a bare file (a manifest carries its own per source).
        format: parser name for a bare file (``ductam-report inspect`` lists them); sniffed
            when None.
        allow_roots: directories outside the trial directory a manifest's sources may be in
            (:func:`check_confined`).
        jobs: processes that parse a manifest's sources (1: this one only; the result is the
            same, each source is parsed by one process either way).

    Raises:
        ParseError: the path, the manifest or a source cannot be read at all (one line naming
            the file and the reason). Readable damage is kept and reported in ``trial.issues``.
    """
    p = Path(path)
    manifest_path = find_manifest(p)
    if manifest_path is None:
        data = load_source(p, options, format)
        meta = TrialMeta(name=p.stem if p.is_file() else p.name,
                         mode=mode_from_events([data]), vehicle=(options or ParseOptions()).vehicle)
        return _assemble(meta, [data])
    manifest = read_manifest(manifest_path)
    for entry in manifest.sources:
        check_confined(manifest_path, entry.path, allow_roots)
    sources = _parse_sources(manifest, jobs)
    meta = TrialMeta(
        name=manifest.name, task=manifest.task,
        mode=manifest.mode if manifest.mode is not None else mode_from_events(sources),
        vehicle=manifest.vehicle, vehicle_body=manifest.vehicle_body, objects=manifest.objects,
        notes=manifest.notes, extra={k: str(v) for k, v in manifest.setup.items()},
        seed=manifest.seed, vehicle_stated=manifest.vehicle_stated,
    )
    return _assemble(meta, sources)


