"""``atn-viz validate GUIDEWAY``: frame, continuity, closure and design-limit checks; a
network file gets the network's checks (docs/network.md)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from atn_viz.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    alignment_option,
    is_network,
    load,
    to_json,
)
from atn_viz.errors import InputError

HELP = "frame, continuity and design checks of a guideway"
ONE_BLAS_THREAD = True  # its matrices are small (atn_viz.cli.one_blas_thread)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("guideway", type=Path, help="a guideway: .toml, .ifc (IFC 4.3), .xml (LandXML)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    alignment_option(p)


def run(args: argparse.Namespace) -> int:
    if is_network(args.guideway):
        return _validate_network(args)
    from atn_viz.geometry.validation import validate

    guideway = load(args.guideway, args.alignment)
    report = validate(guideway)
    site_report = None
    if guideway.site is not None:  # the site's checks (docs/site.md)
        from atn_viz.site.checks import check_site

        site_report = check_site(guideway, guideway.site)  # type: ignore[arg-type]
        report.checks += site_report.checks
    is_ifc = args.guideway.suffix.lower() == ".ifc"
    gap = None
    if is_ifc:
        from atn_viz.io.ifc import representation_gap

        gap = representation_gap(args.guideway, guideway.name, guideway)
    if args.json:
        out = report.as_dict()
        out["notes"] = list(guideway.notes)
        if site_report is not None:
            out.update(site_json(guideway, guideway.site, site_report))
        if is_ifc:
            out["representation_gap"] = (
                None
                if gap is None
                else {"value_m": gap[0], "at_station_m": gap[1] + guideway.start_station_m}
            )
        print(to_json(out))
    else:
        print(format_report(report, guideway))
        if site_report is not None:
            print(format_site(guideway, guideway.site, site_report))
        for note in guideway.notes:
            print(f"note: {note}")
        if is_ifc:
            if gap is None:
                print("IFC geometric representation: none in the file (business logic only)")
            else:
                print(
                    f"IFC geometric representation vs business logic: largest distance "
                    f"{gap[0]:.3g} m at station {gap[1] + guideway.start_station_m:.3f} m "
                    "(the representation evaluated by IfcOpenShell)"
                )
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


def _validate_network(args: argparse.Namespace) -> int:
    from atn_viz.network.file import load_network
    from atn_viz.network.validate import format_network_report, validate_network

    if args.alignment is not None:
        raise InputError("a network names its links' alignments itself", key="--alignment")
    report = validate_network(load_network(args.guideway))
    print(to_json(report.as_dict()) if args.json else format_network_report(report))
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


def format_report(report: Any, guideway: Any) -> str:
    """The human table of ``atn-viz validate``."""
    kind = "closed" if guideway.closed else "open"
    lines = [
        f"{report.guideway}: {report.length_m:.3f} m, {kind}, {guideway.kind} layout, "
        f"frame {guideway.frame}",
        f"{'check':<22}{'result':<8}{'worst':>12}{'limit':>12}{'at s [m]':>12}",
    ]
    for c in report.checks:
        result = "skip" if c.skipped else ("pass" if c.passed else "FAIL")
        value, limit, at = c.cells()
        lines.append(f"{c.name:<22}{result:<8}{value:>12}{limit:>12}{at:>12}")
        if c.message and not c.skipped and (not c.passed or c.limit is None):
            lines.append(f"    {c.message}")
    fr = report.frenet
    note = f"Frenet frame: orthonormality {fr.max_orthonormality_error:.2g} where defined"
    if report.frenet_undefined_m:
        spans = ", ".join(f"{a:.1f}–{b:.1f}" for a, b in report.frenet_undefined_m[:4])
        more = " …" if len(report.frenet_undefined_m) > 4 else ""
        note += f"; undefined (κ = 0) at s {spans}{more} m"
    if report.frenet_flips_m:
        note += "; flips at s " + ", ".join(f"{x:.1f}" for x in report.frenet_flips_m[:6]) + " m"
    lines.append(note)
    failed = [c.name for c in report.checks if not c.passed]
    total = len(report.checks)
    if failed:
        lines.append(f"FAILED: {len(failed)} of {total} checks ({', '.join(failed)})")
    else:
        skipped = sum(c.skipped for c in report.checks)
        lines.append(
            f"passed: {total - skipped} checks" + (f", {skipped} skipped" if skipped else "")
        )
    return "\n".join(lines)


def site_json(guideway: Any, site: Any, report: Any) -> dict[str, Any]:
    """``columns`` and ``crossings`` of a guideway on its site (docs/site.md)."""
    from atn_viz.site import report as site_report  # only for a guideway on a site

    return site_report.site_json(guideway, site, report)


def format_site(guideway: Any, site: Any, report: Any) -> str:
    """The site's summary under the checks: terrain, CRS, zones, columns, crossings."""
    from atn_viz.site import report as site_report

    return site_report.format_site(guideway, site, report)
