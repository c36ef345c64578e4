"""``teleop-sim report``: markdown report with the paper's tables from a results dir (argv parsed here)."""

from __future__ import annotations

import sys

from teleop_sim.evaluate.session import EvaluationError


def register(subparsers) -> None:
    p = subparsers.add_parser("report", help="write reports/NAME/README.md (+ PNGs) from evaluation results",
                              description=__doc__.splitlines()[0])
    p.add_argument("results", help="results directory written by teleop-sim evaluate")
    p.add_argument("--name", required=True, help="report name: written to REPORTS/NAME/")
    p.add_argument("--reports", default="reports", help="parent directory of reports")
    p.add_argument("--scenes", type=int, default=3, help="rooms drawn from above")
    p.add_argument("--noise-method", default="incremental3d", help="method whose noise sweep fills Table 5")
    p.add_argument("--link", default=None,
                   help="Tables 1-5 from sessions over this link only (default: run.json's default link, else all)")
    p.set_defaults(func=main)


def main(args) -> int:
    from inc3d.errors import check_input_path, check_output_dir
    from teleop_sim.report.builder import build_report  # matplotlib and pandas: only when reporting

    check_input_path(args.results, "results directory", kind="dir")
    check_output_dir(args.reports, "--reports directory", create=False)
    try:
        path = build_report(args.results, args.name, args.reports, args.scenes, args.noise_method, args.link)
    except (EvaluationError, ValueError) as e:
        print(f"teleop-sim report: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0
