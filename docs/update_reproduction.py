"""Put the results of a reproduction run into the docs and the README.

Usage (from the repository root)::

    setmembership reproduce --out /tmp/run
    python docs/update_reproduction.py /tmp/run

copies the run's figures to ``docs/reproduction/`` (Fig. 5 also to
``docs/_static/`` for the README), writes the run's header line and claims table
and the readings of the paper's open points from its ``report.md`` to
``docs/_generated/reproduce_summary.md``, ``reproduce_claims.md``,
``reproduce_draws.md`` (the cheap runs over the perturbed draws) and
``reproduce_readings.md`` (included by ``docs/reproduction.md``),
and replaces the claims table in ``README.md`` between the markers
``<!-- claims:begin -->`` and ``<!-- claims:end -->``. Nothing is typed by hand:
the tables are the run's own.
"""

import os
import shutil
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIGURES = ("fig4_tracking.png", "fig5_parameters.png", "fig6_falsifications.png", "sets_projections.png",
           "payload.png")
HEAD = "<!-- written by: python docs/update_reproduction.py (from a setmembership reproduce run) -->\n\n"


def section(lines, heading):
    """The non-blank lines of ``report.md`` under ``heading`` (up to the next ``## ``)."""
    start = lines.index(heading) + 1
    end = next((i for i in range(start, len(lines)) if lines[i].startswith("## ")), len(lines))
    return "\n".join(line for line in lines[start:end] if line.strip())


def sections(report):
    """The header line, the claims table, the readings and the draws' table of ``report.md``."""
    lines = report.splitlines()
    summary = next(line for line in lines if "simulated runs" in line)
    draws = "## The cheap runs over the draws"
    return (summary, section(lines, "## The paper's claims"),
            section(lines, "## Where the paper is ambiguous, and the reading taken"),
            section(lines, draws) if draws in lines else "(this run had one draw of each run)")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print(__doc__)
        return 2
    run = argv[0]
    with open(os.path.join(run, "report.md"), encoding="utf-8") as fh:
        summary, table, readings, draws = sections(fh.read())
    out = os.path.join(ROOT, "docs", "_generated")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "reproduce_summary.md"), "w", encoding="utf-8") as fh:
        fh.write(HEAD + summary + "\n")
    with open(os.path.join(out, "reproduce_claims.md"), "w", encoding="utf-8") as fh:
        fh.write(HEAD + table + "\n")
    with open(os.path.join(out, "reproduce_readings.md"), "w", encoding="utf-8") as fh:
        fh.write(HEAD + readings + "\n")
    with open(os.path.join(out, "reproduce_draws.md"), "w", encoding="utf-8") as fh:
        fh.write(HEAD + draws + "\n")
    for name in FIGURES:
        src = os.path.join(run, name)
        if os.path.exists(src):
            shutil.copyfile(src, os.path.join(ROOT, "docs", "reproduction", name))
    if os.path.exists(os.path.join(run, "fig5_parameters.png")):
        shutil.copyfile(os.path.join(run, "fig5_parameters.png"), os.path.join(ROOT, "docs", "_static",
                                                                                "fig5_parameters.png"))
    readme = os.path.join(ROOT, "README.md")
    with open(readme, encoding="utf-8") as fh:
        text = fh.read()
    begin, end = "<!-- claims:begin -->", "<!-- claims:end -->"
    if begin in text and end in text:
        block = f"{begin}\n{HEAD}{summary}\n\n{table}\n{end}"
        text = text[:text.index(begin)] + block + text[text.index(end) + len(end):]
        with open(readme, "w", encoding="utf-8") as fh:
            fh.write(text)
    print(f"updated docs/_generated/reproduce_*.md, docs/reproduction/*.png and README.md from {run}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
