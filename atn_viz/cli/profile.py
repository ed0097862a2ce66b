"""``atn-viz profile GUIDEWAY --plot F.png``: the profile sheet of a guideway on its site
(beam, cabin envelope, ground line, columns, zone crossings, stations; the plan with the
zones), and the site's checks printed (docs/site.md, "The profile sheet"); of a network, one
link's sheet (``--link NAME``) or every link's site checks (docs/site.md, "Networks")."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from atn_viz.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    alignment_option,
    check_outputs,
    inputs_of,
    is_network,
    load,
    png_option,
    to_json,
    write,
)
from atn_viz.errors import InputError

if TYPE_CHECKING:
    from atn_viz.network.model import Network

HELP = "the profile sheet of a guideway on its site (PNG)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("guideway", type=Path, help="a guideway or network file with a [site]")
    p.add_argument("--plot", type=Path, help="write the profile sheet (F.png)")
    p.add_argument("--json", action="store_true", help="print the site's checks as JSON")
    p.add_argument("--link", metavar="NAME", help="a network's link: its profile sheet")
    alignment_option(p)


def run(args: argparse.Namespace) -> int:
    png_option(args.plot)
    if is_network(args.guideway):
        return _network(args)
    if args.link is not None:
        raise InputError(
            f"names a network's link; {args.guideway} is a guideway file", key="--link"
        )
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
        from atn_viz.site.report import site_json

        print(
            to_json(
                {
                    "guideway": guideway.name,
                    "passed": passed,
                    "checks": [c.as_dict() for c in report.checks],
                    **site_json(guideway, site, report),
                }
            )
        )
    else:
        from atn_viz.site.report import format_site

        for c in report.checks:
            value, limit, at = c.cells()
            result = "pass" if c.passed else "FAIL"
            print(f"{c.name:<22}{result:<8}{value:>12}{limit:>12}{at:>12}")
        print(format_site(guideway, site, report))
        if args.plot is not None:
            print(f"wrote {args.plot}")
    return EXIT_OK if passed else EXIT_CHECK_FAILED


def _network(args: argparse.Namespace) -> int:
    """A network on its site: one link's sheet and checks, or every link's checks."""
    from atn_viz.network.file import load_network
    from atn_viz.network.site import (
        check_network_site,
        check_rows,
        format_network_site,
        network_site_json,
        site_of_network,
    )

    if args.alignment is not None:
        raise InputError("a network names its links' alignments itself", key="--alignment")
    net = load_network(args.guideway)
    ns = site_of_network(net)
    if ns is None:
        raise InputError(
            "has no [site]: the profile sheet draws the links over their ground (docs/site.md)",
            str(args.guideway),
            "site",
        )
    if args.link is not None and args.link not in net.links:
        shown = ", ".join(list(net.links)[:8]) + (" …" if len(net.links) > 8 else "")
        raise InputError(f"no link named {args.link[:60]!r} (links: {shown})", key="--link")
    if args.plot is not None and args.link is None:
        raise InputError("a profile sheet is one link's: give --link NAME", key="--plot")
    inputs = network_inputs(net)
    check_outputs([(args.plot, "--plot")], inputs)
    report = check_network_site(net, None if args.link is None else [args.link])
    if args.plot is not None:
        from atn_viz.viz.profile_sheet import profile_sheet

        ls = report.links[args.link]
        write(
            args.plot,
            lambda p: profile_sheet(ls.guideway, ns.site, ls.report, p),
            inputs,
            "--plot",
        )
    if args.json:
        out = {"network": net.name, "link": args.link, "passed": report.passed}
        print(to_json({**out, **network_site_json(report)}))
    else:
        for name, passed, c, message in check_rows(report):
            value, limit, _ = c.cells()
            print(f"{name:<22}{'pass' if passed else 'FAIL':<8}{value:>12}{limit:>12}  {message}")
        print(format_network_site(report))
        if args.plot is not None:
            print(f"wrote {args.plot}")
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


def network_inputs(net: Network) -> list[Path]:
    """The files a network's command reads: the network, its links' guideways, its site's."""
    ns = net.site
    files = [Path(net.source)]
    for link in net.links.values():
        files += inputs_of(link.guideway)
    files += [Path(f) for f in getattr(getattr(ns, "site", None), "files", ())]
    return list(dict.fromkeys(files))
