"""Plain-text layout shared by every layer: aligned tables and prose fitted to the terminal, counted nouns,
user text made safe to show."""

import re
import shutil
import textwrap

MIN_WRAP = 12  # a column is never wrapped narrower than this: below it every word breaks

# C0/C1 controls (ESC starts CSI/OSC sequences) and the bidi overrides that reorder the screen
_UNSAFE = re.compile(r"[\x00-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")


def shown(text):
    """`text` as it may reach a terminal: control characters (ESC, OSC, newlines, bidi overrides)
    become visible escapes such as \\x1b, so a name or note can never drive the terminal."""

    def escape(match):
        code = ord(match.group(0))
        return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"

    return _UNSAFE.sub(escape, str(text))


def plural(count, noun):
    """`1 shot`, `2 shots`."""
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


def terminal_width():
    """Columns to lay text out in: $COLUMNS or the terminal's width; None (no limit) for a pipe or file."""
    columns = shutil.get_terminal_size((0, 0)).columns
    return columns if columns > 1 else None


def wrap(text, width=None, indent="  "):
    """Each line of `text` broken between words to fit `width` (default: the terminal's), continued
    under `indent` plus the line's own leading spaces; unchanged when there is no width to fit."""
    width = width or terminal_width()
    if not width:
        return text
    lines = []
    for line in text.split("\n"):
        lead = line[: len(line) - len(line.lstrip(" "))]
        lines += textwrap.wrap(line, width, subsequent_indent=lead + indent, break_on_hyphens=False) or [""]
    return "\n".join(lines)


def table(rows, headers, align=None, width=None, optional=()):
    """Rows of cells as aligned text lines (numbers right-aligned unless `align` says otherwise).

    Wider than `width` (default: the terminal's), the widest left-aligned text columns are
    narrowed and their cells wrapped between words onto continuation lines, then headings are
    wrapped over their columns; if it still does not fit, the `optional` columns (indices, the
    first to go first) are left out and a last line names them. No line then wraps mid-word.
    """
    cells = [[shown(h) for h in headers]] + [["" if c is None else shown(c) for c in row] for row in rows]
    align = list(align or ["<" if i == 0 else ">" for i in range(len(headers))])
    limit = width or terminal_width()
    keep = list(range(len(headers)))
    widths = _fit(cells, keep, align, limit)
    for column in optional:
        if not limit or _line_width(widths) <= limit:
            break
        keep.remove(column)
        widths = _fit(cells, keep, align, limit)
    widths = _fit(cells, keep, align, limit, headings=True)
    lines = []
    for n, row in enumerate(cells):
        # a column empty in every row has width 0, which textwrap refuses: it has nothing to wrap
        parts = [(textwrap.wrap(row[i], w, break_on_hyphens=False) if w else []) or [""] for i, w in zip(keep, widths)]
        for k in range(max(len(p) for p in parts)):
            line = "  ".join(f"{(p[k] if k < len(p) else ''):{align[i]}{w}}" for p, i, w in zip(parts, keep, widths))
            lines.append(line.rstrip())
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    left_out = [cells[0][i] for i in range(len(headers)) if i not in keep]
    if left_out:
        note = f"(left out to fit the terminal: {', '.join(left_out)}; a wider one or --json shows them)"
        lines.append(wrap(note, limit))
    return "\n".join(lines)


def _line_width(widths):
    return sum(widths) + 2 * (len(widths) - 1)


def _fit(cells, keep, align, limit, headings=False):
    """Widths of the `keep` columns, narrowed until a line fits `limit`: the widest text column a
    character at a time (the first column, which names the row, last), then (`headings`) headings
    wrapped over their column."""
    widths = [max(len(row[i]) for row in cells) for i in keep]
    if not limit:
        return widths
    text_columns = [k for k, i in enumerate(keep) if align[i] == "<"]
    flexible = [k for k in text_columns if keep[k] > 0] or text_columns
    while _line_width(widths) > limit:
        candidates = [k for k in flexible if widths[k] > MIN_WRAP]
        if not candidates:
            break
        widths[max(candidates, key=lambda k: widths[k])] -= 1
    for k, i in enumerate(keep if headings else ()):  # a heading needs no more room than its longest word
        if _line_width(widths) <= limit:
            break
        body = max([len(row[i]) for row in cells[1:]] or [0])
        widths[k] = min(widths[k], max(body, *(len(word) for word in cells[0][i].split()), 1))
    return widths
