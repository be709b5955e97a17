"""A debrief in one self-contained HTML file: the setup's inputs, the quasi-static table, the
stability modes, the time-domain verdict, the sweep with its pick and the lap, each with its
picture inline as SVG (no script, no network, nothing outside the file), readable printed to PDF.

Every text from a file (a setup's name, a file name, a note) is escaped: a name is never markup.
"""

from __future__ import annotations

import html
import re
import tempfile
from datetime import datetime, timezone
from pathlib import Path

from ridecalc.errors import InputError
from ridecalc.output.report import Report, _cell

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto; max-width: 1100px;
       color: #1a1a1a; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.25em; margin-top: 1.8em;
     border-bottom: 1px solid #ccc; }
.meta { color: #555; font-size: 0.9em; }
.answer { background: #f3f7fb; border-left: 4px solid #2b6cb0; padding: 0.6em 1em; white-space: pre-wrap;
          font-family: ui-monospace, monospace; font-size: 0.85em; }
table { border-collapse: collapse; font-size: 0.8em; margin: 0.6em 0; }
th, td { padding: 2px 8px; border-bottom: 1px solid #e3e3e3; text-align: right; white-space: nowrap; }
th:first-child, td:first-child { text-align: left; }
thead th { background: #f2f2f2; position: sticky; top: 0; }
.notes { font-size: 0.85em; color: #333; white-space: pre-wrap; font-family: ui-monospace, monospace; }
figure { margin: 0.8em 0; page-break-inside: avoid; } figure svg { max-width: 100%; height: auto; }
details summary { cursor: pointer; color: #2b6cb0; }
.scroll { overflow-x: auto; }
@media print { body { margin: 0; max-width: none; } .scroll { overflow: visible; }
               table { font-size: 6.5pt; width: 100%; } th, td { padding: 1px 3px; white-space: normal; }
               h2 { page-break-after: avoid; } table { page-break-inside: auto; } tr { page-break-inside: avoid; } }
"""

MAX_ROWS = 120  # a table longer than this shows its first rows (the CSV has them all)


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def table(rep: Report, columns: list[str] | None = None) -> str:
    """A report's rows as an HTML table (its table's columns, numbers as the table prints them)."""
    cols = columns or rep.table_columns or rep.columns
    idx = [rep.columns.index(c) for c in cols if c in rep.columns]
    by_row = rep.columns[0] in ("quantity", "figure", "key")
    out = ["<div class=scroll><table><thead><tr>" + "".join(f"<th>{_e(rep.columns[i])}</th>" for i in idx) +
           "</tr></thead><tbody>"]
    for r, row in enumerate(rep.rows[:MAX_ROWS]):
        cells = [_cell(row[i], str(row[0]) if by_row and i > 0 else rep.columns[i], rep.digits) for i in idx]
        mark = rep.marks.get(r)
        style = " style=\"font-weight:bold\"" if mark else ""
        out.append(f"<tr{style}>" + "".join(f"<td>{_e(c)}</td>" for c in cells) + "</tr>")
    out.append("</tbody></table></div>")
    if len(rep.rows) > MAX_ROWS:
        out.append(f"<p class=meta>{MAX_ROWS} of {len(rep.rows)} rows shown (-f csv gives them all)</p>")
    return "".join(out)


def notes(lines) -> str:
    text = "\n".join(str(x) for x in lines if str(x).strip())
    return f"<div class=notes>{_e(text)}</div>" if text else ""


def svg_of(result) -> str | None:
    """A result's picture as inline SVG; "" when it has none (or not for this kind of car: a
    quarter car's solve), None when matplotlib is not installed."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "picture.svg"
        try:
            result.plot(path)
        except (TypeError, InputError):  # a result without a picture, or one this kind of car has not
            return ""
        text = path.read_text()
    text = re.sub(r"^<\?xml[^>]*>\s*", "", text)
    text = re.sub(r"<!DOCTYPE[^>]*>\s*", "", text)
    return text


def figure(result, caption: str) -> str:
    svg = svg_of(result)
    if svg is None:
        return "<p class=meta>(no picture: the plot extra, matplotlib, is not installed)</p>"
    return f"<figure>{svg}<figcaption class=meta>{_e(caption)}</figcaption></figure>" if svg else ""


def document(setup, sections: list[tuple[str, str]], inputs: list[tuple[str, str]], answer: list[str],
             version: str) -> str:
    """The whole page: title, when and with what, the answer first, then each section."""
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    rows = "".join(f"<tr><td>{_e(n)}</td><td>{_e(h)}</td></tr>" for n, h in inputs)
    body = [f"<h1>{_e(setup.name)}: debrief</h1>",
            f"<p class=meta>ridecalc {_e(version)}, {_e(when)}; top speed {_e(f'{setup.top_speed_kph:g}')} kph</p>",
            "<h2>The answer</h2>", f"<div class=answer>{_e(chr(10).join(answer))}</div>",
            "<h2>Inputs</h2><div class=scroll><table><thead><tr><th>file</th><th>sha256 (first 16)</th></tr></thead>"
            f"<tbody>{rows}</tbody></table></div>"]
    for title, content in sections:
        body.append(f"<h2>{_e(title)}</h2>{content}")
    return ("<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8>"
            "<meta name=viewport content=\"width=device-width, initial-scale=1\">"
            f"<title>{_e(setup.name)}: debrief</title><style>{CSS}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")
