"""The user documentation in docs/ stays true to the code (issue 16, item 3).

(a) docs/behaviours.md and docs/plugins.md are what :mod:`ace_bt.docgen` renders from the
registry now; (b) every key a parser accepts is documented in docs/formats.md, in the section
of its format; (c) every relative link in README.md and docs/ resolves to a file of the
checkout, and neither the README nor ``--help`` points outside it.

The accepted keys are read from the parsers themselves: their module-level key tuples
(``TOP_KEYS``, ``NODE_KEYS``, ``WORLD_KEYS_*``, ``TOP_REQUIRED``/``TOP_OPTIONAL``) and the
tuples each passes to its key checks (``Reader.keys``, ``expect_keys``), found by reading the
source, so a key added to a parser fails this test until formats.md documents it.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from ace_bt import docgen
from ace_bt.plugins import Registry

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

# ===================================================================== (a) generated ==


@pytest.fixture(scope="module")
def registry() -> Registry:
    return docgen.builtin_registry()


@pytest.fixture(scope="module")
def rendered(registry: Registry) -> dict[str, str]:
    return docgen.render_all(registry)


@pytest.mark.parametrize("page", sorted(docgen.PAGES))
def test_generated_page_matches_the_registry(rendered: dict[str, str], page: str) -> None:
    path = DOCS / page
    assert path.is_file(), f"docs/{page} is missing: generate it with `{docgen.REGENERATE}`"
    assert path.read_text(encoding="utf-8") == rendered[page], (
        f"docs/{page} is stale (a behaviour, plugin or parameter changed): regenerate it with "
        f"`{docgen.REGENERATE}` (or `python -m ace_bt.docgen`) and commit the result"
    )


def test_generated_pages_list_every_registered_name(
    registry: Registry, rendered: dict[str, str]
) -> None:
    for name in registry.behaviours:
        assert f"### `{name}`" in rendered["behaviours.md"], name
    for stage, plugins in registry.stages.items():
        assert f"## Stage `{stage}`" in rendered["plugins.md"]
        for name in plugins:
            assert f"### `{name}`" in rendered["plugins.md"], (stage, name)


def test_a_new_behaviour_changes_the_page(registry: Registry) -> None:
    """A behaviour registered later shows up, with its parameters, ports and docstrings."""
    from dataclasses import dataclass
    from typing import ClassVar

    from ace_bt.tree.behaviour import AceBehaviour, PortInformation

    @dataclass(frozen=True)
    class WaveParams:
        times: int = 2
        """How often to wave."""

    class Wave(AceBehaviour):
        """Wave at a person.

        More text that is not the summary.
        """

        NAME = "wave_for_docs_test"
        Params = WaveParams
        INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
            "tracks": PortInformation(tuple, description="people")
        }
        DEFAULT_KEYS: ClassVar[dict[str, str]] = {"tracks": "/tracks"}

    before = docgen.render_behaviours(registry)
    grown = Registry(dict(registry.stages), {**registry.behaviours, Wave.NAME: Wave})
    after = docgen.render_behaviours(grown)
    assert before != after
    section = after.split("### `wave_for_docs_test`", 1)[1].split("\n### ", 1)[0]
    assert "Wave at a person." in section and "More text" not in section
    assert "| `times` | `int` | `2` | How often to wave. |" in section
    assert "| `tracks` | in | `tuple` | `/tracks` | people |" in section


def test_field_docs_and_defaults() -> None:
    from dataclasses import dataclass, field

    @dataclass(frozen=True)
    class P:
        a: int
        """Needed | really."""
        b: tuple[float, ...] = (1.0, 2.0)
        c: str | None = None
        """Maybe."""
        d: list[int] = field(default_factory=list)

    rows = docgen.params_rows(P)
    assert rows[0] == ["`a`", "`int`", "*required*", "Needed \\| really."]
    assert rows[1][2] == "`[1.0, 2.0]`" and rows[1][3] == ""
    assert rows[2][1] == "`str \\| None`" and rows[2][2] == "`null`"
    assert rows[3][2] == "`[]`"


def test_docs_command_check_and_write(
    tmp_path: Path,
    capsys: pytest.CaptureFixture,
    monkeypatch: pytest.MonkeyPatch,
    registry: Registry,
) -> None:
    from ace_bt.cli import main

    monkeypatch.setattr(docgen, "builtin_registry", lambda: registry)  # build it once

    assert main(["docs", "--check", "-o", str(tmp_path)]) == 1
    assert docgen.REGENERATE in capsys.readouterr().err
    assert main(["docs", "-o", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(docgen.PAGES)
    assert main(["docs", "--check", "-o", str(tmp_path)]) == 0
    assert main(["docs", "--check", "-o", str(DOCS)]) == 0


# ======================================================================= (b) formats ==

PARSERS = {
    "Tree files": ("ace_bt/tree/load.py", "ace_bt/tree/nodes.py"),
    "World files": ("ace_bt/sim/parse.py",),
    "Dialogue scripts": ("ace_bt/sim/dialogue.py",),
    "Experiment files": ("ace_bt/experiment.py",),
}
"""formats.md section → the parser modules whose keys it must document."""

EXTRA_KEYS = {"Experiment files": {"generate"}}
"""Keys a parser tests without a key tuple (experiment.py: ``set(item) == {"generate"}``)."""

KEY_CHECKS = {"keys", "expect_keys"}
"""The functions a parser hands its allowed keys to (Reader.keys, validation.expect_keys)."""

NOT_KEYS = {"REQUIRED_STAGES", "SKIP", "COMPOSITES", "POLICIES"}
"""Module-level tuples of those modules that are not keys of the format."""


def _strings(node: ast.AST, names: dict[str, ast.AST]) -> set[str]:
    """String constants in a tuple/list expression (module-level names resolved)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return {node.value}
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return set().union(*(_strings(e, names) for e in node.elts))
    if isinstance(node, ast.Starred):
        return _strings(node.value, names)
    if isinstance(node, ast.Dict):  # NODE_KEYS: node type -> its keys (values only)
        return set().union(*(_strings(v, names) for v in node.values))
    if isinstance(node, ast.Name) and node.id in names:
        return _strings(names[node.id], names)
    if isinstance(node, ast.Subscript):
        return _strings(node.value, names)
    return set()


def accepted_keys(module: str) -> set[str]:
    """Every key a parser module accepts, from its key tuples and its key checks."""
    tree = ast.parse((ROOT / module).read_text(encoding="utf-8"))
    names: dict[str, ast.AST] = {}
    for stmt in tree.body:
        if isinstance(stmt, ast.Assign) and len(stmt.targets) == 1:
            target = stmt.targets[0]
            if isinstance(target, ast.Name):
                names[target.id] = stmt.value
    keys: set[str] = set()
    for name, value in names.items():
        if ("KEYS" in name or name.startswith("TOP_")) and name not in NOT_KEYS:
            keys |= _strings(value, names)
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
        if called in KEY_CHECKS:
            # tuples only: the `where` argument is an f-string, never a tuple
            for arg in [*node.args, *(k.value for k in node.keywords)]:
                if isinstance(arg, (ast.Tuple, ast.List, ast.Name)):
                    keys |= _strings(arg, names)
        elif called == "check_keys":  # NodeParser.check_keys(raw, t, kind, allowed, ...)
            keys |= _strings(node.args[3], names) if len(node.args) > 3 else set()
    return keys


def _section(text: str, title: str) -> str:
    parts = re.split(r"^## ", text, flags=re.M)
    for part in parts:
        if part.startswith(title):
            return part
    raise AssertionError(f"docs/formats.md has no section '## {title}'")


def test_the_key_collector_finds_known_keys() -> None:
    assert {"tree", "root", "memory", "policy", "remap", "file"} <= accepted_keys(
        "ace_bt/tree/load.py"
    ) | accepted_keys("ace_bt/tree/nodes.py")
    world = accepted_keys("ace_bt/sim/parse.py")
    assert {"bounds", "approach", "legs", "misleads", "loop", "axis", "circle"} <= world
    assert {"answers", "point_to", "bearing"} <= accepted_keys("ace_bt/sim/dialogue.py")
    exp = accepted_keys("ace_bt/experiment.py")
    assert {"seeds", "time_limit_s", "blocks", "seed", "description"} <= exp
    assert "." not in world | exp  # pieces of f-strings are not keys


@pytest.mark.parametrize("section", sorted(PARSERS))
def test_every_accepted_key_is_documented(section: str) -> None:
    text = _section((DOCS / "formats.md").read_text(encoding="utf-8"), section)
    keys = set().union(*(accepted_keys(m) for m in PARSERS[section])) | EXTRA_KEYS.get(
        section, set()
    )
    missing = sorted(k for k in keys if f"`{k}`" not in text)
    assert not missing, (
        f"docs/formats.md, section '{section}', does not document the keys {missing} "
        f"that {', '.join(PARSERS[section])} accept: add them (type, default, meaning)"
    )


def test_every_vocabulary_value_is_documented() -> None:
    from ace_bt.sim.spec import AREA_KINDS, ASK_VALUES, REPLY_VALUES, TURN_VALUES
    from ace_bt.tree.spec import POLICIES

    text = (DOCS / "formats.md").read_text(encoding="utf-8")
    values = {*AREA_KINDS, *ASK_VALUES, *REPLY_VALUES, *TURN_VALUES, *POLICIES}
    missing = sorted(v for v in values if f"`{v}`" not in text)
    assert not missing, f"docs/formats.md does not name the values {missing}"


def test_every_error_code_is_explained() -> None:
    from ace_bt.errors import ErrorCode

    text = (DOCS / "frames-and-outputs.md").read_text(encoding="utf-8")
    missing = sorted(c.value for c in ErrorCode if f"| `{c.value}` |" not in text)
    assert not missing, f"docs/frames-and-outputs.md does not explain the error codes {missing}"


def test_every_summary_field_is_explained() -> None:
    from ace_bt.runner.summary import SUMMARY_FIELDS

    text = (DOCS / "frames-and-outputs.md").read_text(encoding="utf-8")
    missing = sorted(f for f in SUMMARY_FIELDS if f"| `{f}` |" not in text)
    assert not missing, (
        f"docs/frames-and-outputs.md (summary.json) does not explain the fields {missing}"
    )


# ========================================================================= (c) links ==

LINK = re.compile(r"(?<!\!)\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)|!\[[^\]]*\]\(([^)\s]+)\)")


def _markdown_files() -> list[Path]:
    return [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]


def _strip_code(text: str) -> str:
    """Markdown without fenced code blocks (links are not followed there)."""
    return re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)


def test_docs_folder_exists_with_an_index() -> None:
    assert (DOCS / "README.md").is_file()
    index = (DOCS / "README.md").read_text(encoding="utf-8")
    for page in sorted(p.name for p in DOCS.glob("*.md") if p.name != "README.md"):
        assert f"]({page}" in index, f"docs/README.md does not link {page}"


def anchors(md: Path) -> set[str]:
    """The fragments a code host makes for a Markdown file: GitHub's heading slugs
    (duplicates numbered -1, -2, ...) and explicit ``<a id="...">`` anchors."""
    text = _strip_code(md.read_text(encoding="utf-8"))
    found = set(re.findall(r'<a id="([^"]+)"', text))
    counts: dict[str, int] = {}
    for heading in re.findall(r"^#{1,6} +(.+?) *$", text, flags=re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        n = counts.get(slug, 0)
        counts[slug] = n + 1
        found.add(slug if n == 0 else f"{slug}-{n}")
    return found


@pytest.mark.parametrize("md", _markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(md: Path) -> None:
    bad = []
    for match in LINK.finditer(_strip_code(md.read_text(encoding="utf-8"))):
        target = match.group(1) or match.group(2)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):
            continue  # a URL (https:, mailto:)
        file, _, fragment = target.partition("#")
        path = (md.parent / file).resolve() if file else md
        if not path.exists():
            bad.append(f"{target} (no such file)")
        elif ROOT not in path.parents and path != ROOT:
            bad.append(f"{target} (outside the checkout)")
        elif fragment and path.suffix == ".md" and fragment not in anchors(path):
            bad.append(f"{target} (no such heading in {path.name})")
    assert not bad, f"{md.relative_to(ROOT)}: broken links: {bad}"


def test_anchors_follow_the_code_host() -> None:
    page = DOCS / "writing-a-plugin.md"
    assert {"checking-a-plugin-check_plugin", "observers"} <= anchors(page)
    assert "eventsjsonl" in anchors(DOCS / "frames-and-outputs.md")


def test_readme_and_help_point_inside_the_checkout() -> None:
    from ace_bt.cli import build_parser

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    top = "\n".join(readme.splitlines()[:20])
    assert "](docs/README.md)" in top, "the README links docs/ near its top"
    texts = {"README.md": readme, "ace-bt --help": build_parser().format_help()}
    parser = build_parser()
    for action in parser._subparsers._group_actions:  # every sub-command's --help
        for name, sub in action.choices.items():
            texts[f"ace-bt {name} --help"] = sub.format_help()
    for where, text in texts.items():
        for outside in ("SPEC.md", "ALGORITHMS.md", "../shared", "shared folder"):
            assert outside not in text, f"{where} points outside the checkout ({outside})"
