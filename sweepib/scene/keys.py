"""The scene-keys page: every key of every scene section and of every
registered mechanism, with its type, default, allowed values and doc, read
from the schema's field metadata (``range``, ``choices``, ``doc``).

``python -m sweepib.scene.keys > docs/guide/scene_keys.md`` writes the page;
``tests/test_scene_keys.py`` holds the committed page equal to it.
"""
from __future__ import annotations

import inspect
import math
import re
import sys
from dataclasses import MISSING, fields

from .load import _SECTIONS, field_classes
from .schema import MechanismSpec

COMMAND = "python -m sweepib.scene.keys > docs/guide/scene_keys.md"

_HEADER = f"""# Scene keys

Every key a scene file may hold, by section, with its type, its default
(the schema's: a scene file, `base:` or a preset may set another), the
values it allows and what it means. Units are SI unless the key says
otherwise. Any key can be set from the command line as
`--set section.key=value`, and is checked the same way as in a file.
How scene files are built: [scenes.md](scenes.md).

<!-- generated from the schema by `{COMMAND}`; do not edit by hand -->
"""


def _first_paragraph(text: str | None) -> str:
    return _prose(inspect.cleandoc(text).split("\n\n")[0]) if text else ""


def _prose(text: str) -> str:
    """One line, the pages it names linked."""
    return _PAGE.sub(_link, " ".join(str(text).split()))


def _cell(text: str) -> str:
    """Table-cell text: one line, pipes escaped, the pages it names linked."""
    return _prose(str(text).replace("|", "\\|"))


_PAGE = re.compile(r"docs/(?:(studies|guide)/)?(\w+)\.md")


def _link(m) -> str:
    """A page named in a doc as a link from docs/guide/: measurement pages live in docs/studies/."""
    folder, name = m.group(1) or "studies", m.group(2)
    return f"[{name}]({name}.md)" if folder == "guide" else f"[{name}](../studies/{name}.md)"


def _number(v) -> str:
    """A number as short as it reads exactly: 1025, 1e7, 3.5e-5, 0.0005."""
    if isinstance(v, int) or (float(v).is_integer() and abs(v) < 1e6):
        return str(int(v))
    short = re.sub(r"e([+-])0*(\d)", lambda m: "e" + m.group(1).strip("+") + m.group(2), f"{v:g}")
    return short if float(short) == v else repr(v)


def _range(lo, hi, lo_open, hi_open) -> str:
    """A field's allowed range as it reads: [0, 1), > 0, <= 5, any number."""
    if math.isinf(lo) and math.isinf(hi):
        return "any number"
    if math.isinf(lo):
        return ("<" if hi_open else "<=") + " " + _number(hi)
    if math.isinf(hi):
        return (">" if lo_open else ">=") + " " + _number(lo)
    return ("(" if lo_open else "[") + f"{_number(lo)}, {_number(hi)}" + (")" if hi_open else "]")


def _value(v) -> str:
    """A default as it would be written in YAML."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return _number(v)
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def _type(f) -> str:
    """The field's YAML type in words: ``float or null``, ``list``."""
    ann = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    words = {"None": "null", "str": "text", "tuple": "list", "Any": "mapping"}
    return " or ".join(words.get(a.strip(), a.strip()) for a in ann.split("|"))


def _allowed(f) -> str:
    rng, choices = f.metadata.get("range"), f.metadata.get("choices")
    parts = []
    if f.metadata.get("length") is not None:
        return f"{f.metadata['length']} numbers in {_range(*rng)}, increasing"
    if rng is not None:
        parts.append(_range(*rng))
    if choices is not None:
        listed = ", ".join(f"`{c}`" for c in choices)
        parts.append(f"any of {listed}" if _type(f) == "list" else listed)
    return " or ".join(parts)


def _default(f) -> str:
    if f.default is not MISSING:
        return _value(f.default)
    if f.default_factory is not MISSING:
        return _value(f.default_factory())
    return ""


def key_rows(cls, narrower: dict | None = None) -> list[tuple[str, str, str, str, str]]:
    """(key, type, default, allowed, doc) of each field of a section's dataclass;
    ``narrower``: a mechanism's effective ranges at its defaults
    (``Mechanism.effective_ranges``), shown beside the field's own."""
    narrower = narrower or {}

    def allowed(f):
        if f.name not in narrower:
            return _allowed(f)
        *rng, why = narrower[f.name]
        return f"{_allowed(f)}; {_range(*rng)} at the other keys' defaults ({why})"
    return [(f.name, _type(f), _default(f), allowed(f), f.metadata.get("doc", "")) for f in fields(cls)]


def _table(rows) -> list[str]:
    out = ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    for key, typ, default, allowed, doc in rows:
        out.append(f"| `{key}` | {_cell(typ)} | `{_cell(default)}` | {_cell(allowed)} | {_cell(doc)} |")
    return out


def render() -> str:
    """The whole page as Markdown."""
    from ..mechanisms import MECHANISMS

    lines = [_HEADER]
    for name, cls in _SECTIONS.items():
        lines += [f"## `{name}`", ""]
        doc = _first_paragraph(cls.__doc__)
        if doc and not doc.startswith(cls.__name__ + "("):
            lines += [doc, ""]
        lines += _table(key_rows(cls)) + [""]
    names = sorted(MECHANISMS)
    lines += ["## `mechanism`", "",
              "`mechanism.name` picks a registered mechanism; the section's other keys are that "
              "mechanism's own parameters, listed below.", ""]
    lines += _table([("name", "text", _value(MechanismSpec.name), ", ".join(f"`{n}`" for n in names),
                      "the pumping mechanism")]) + [""]
    for name in names:
        mech = MECHANISMS[name]
        lines += [f"### `mechanism.name: {name}`", ""]
        doc = _first_paragraph(mech.__doc__) or _first_paragraph(sys.modules[mech.__module__].__doc__)
        if doc:
            lines += [doc, ""]
        rows = key_rows(mech.Params, mech.effective_ranges({}))
        lines += (_table(rows) if rows else ["No parameters of its own."]) + [""]
    lines += _study_knobs()
    return "\n".join(lines).rstrip("\n") + "\n"


def _study_knobs() -> list[str]:
    """The keys measured and not adopted (a field's ``study`` metadata), in one table."""
    rows = [(f"`{section}.{f.name}`" + (f" ({mech})" if mech else ""), _default(f), f.metadata["study"])
            for section, mech, cls in field_classes() for f in fields(cls) if f.metadata.get("study")]
    out = ["## Study knobs", "",
           "Keys the studies measured and the defaults do not use: each is listed above in its section "
           "too, and here with what was found.", "", "| key | default | what the study found |", "|---|---|---|"]
    return out + [f"| {key} | `{_cell(default)}` | {_cell(found)} |" for key, default, found in rows] + [""]


def main() -> int:
    sys.stdout.write(render())
    return 0


if __name__ == "__main__":
    sys.exit(main())
