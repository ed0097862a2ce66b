"""``atn-viz profile GUIDEWAY --plot F.png``: the profile sheet of a guideway on its site
(beam, cabin envelope, ground line, columns, zone crossings, stations; the plan with the
zones), and the site's checks printed (docs/site.md, "The profile sheet")."""

from __future__ import annotations

import argparse
from pathlib import Path

from atn_viz.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    alignment_option,
    check_outputs,
    inputs_of,
    load,
    png_option,
    to_json,
    write,
)
from atn_viz.errors import InputError

HELP = "the profile sheet of a guideway on its site (PNG)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("guideway", type=Path, help="a guideway file with a [site]")
    p.add_argument("--plot", type=Path, help="write the profile sheet (F.png)")
    p.add_argument("--json", action="store_true", help="print the site's checks as JSON")
    alignment_option(p)


def run(args: argparse.Namespace) -> int:
    png_option(args.plot)
    guideway = load(args.guideway, args.alignment)
    if guideway.site is None:
        raise InputError(
            "has no [site]: the profile sheet draws a guideway over its ground (docs/site.md)",
            str(args.guideway),
            "site",
        )
    inputs = inputs_of(args.guideway, guideway)
    check_outputs([(args.plot, "--plot")], inputs)
    from atn_viz.site.checks import check_site, site_of

    site = site_of(guideway)
    assert site is not None
    report = check_site(guideway, site)
    if args.plot is not None:
        from atn_viz.viz.profile_sheet import profile_sheet

        write(args.plot, lambda p: profile_sheet(guideway, site, report, p), inputs, "--plot")
    passed = all(c.passed for c in report.checks)
    if args.json:
        from atn_viz.cli.validate import site_json

        print(
            to_json(
                {
                    "guideway": guideway.name,
                    "passed": passed,
                    "checks": [c.as_dict() for c in report.checks],
                    **site_json(guideway, report),
                }
            )
        )
    else:
        from atn_viz.cli.validate import format_site

        for c in report.checks:
            value, limit, at = c.cells()
            result = "pass" if c.passed else "FAIL"
            print(f"{c.name:<22}{result:<8}{value:>12}{limit:>12}{at:>12}")
        print(format_site(guideway, site, report))
        if args.plot is not None:
            print(f"wrote {args.plot}")
    return EXIT_OK if passed else EXIT_CHECK_FAILED
