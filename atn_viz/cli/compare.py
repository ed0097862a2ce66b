"""``atn-viz compare RUN.rrd ...``: atn-viz recordings side by side in one."""

from __future__ import annotations

import argparse
from pathlib import Path

from atn_viz.cli.common import EXIT_OK, live_viewers, write
from atn_viz.errors import InputError
from atn_viz.io.fields import file_problem

HELP = "recordings of runs side by side in one recording"
RECORDS = True


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recordings", type=Path, nargs="+", metavar="RUN.rrd")
    p.add_argument(
        "--out", type=Path, default=Path("compare.rrd"), help="the combined recording (compare.rrd)"
    )


def run(args: argparse.Namespace) -> int:
    from atn_viz.viz import recording
    from atn_viz.viz.viewers import destinations

    where = destinations(args, args.out, "--out")
    assert where.file is not None
    for path in args.recordings:
        why = file_problem(path)
        if why:
            raise InputError(f"file {why}", str(path))
    slugs = write(
        where.file,
        lambda p: recording.compare_recordings(list(args.recordings), p),
        list(args.recordings),
        "--out",
    )
    print(f"wrote {where.file}: {', '.join(slugs)} side by side")
    live = live_viewers(where, " vs ".join(slugs))
    if live is not None:
        from rerun.chunk import RrdReader

        reader = RrdReader(str(where.file))
        chunks = list(reader.store().stream().to_chunks())
        duration = recording.recording_duration_s(chunks)
        live.log(lambda r: r.send_blueprint(recording.comparison_blueprint(slugs, duration)))
        live.log(lambda r: r.send_chunks(chunks))
        live.close()
    return EXIT_OK
