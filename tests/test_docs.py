"""The README is a front door and the docs are reference, not a lab notebook: both stay short where
they should and say nothing that goes stale with the calendar."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Wording that is true only on the day it was written.
STALE = re.compile(r"\b(this session|last session|next session|earlier session|today'?s?|yesterday|"
                   r"the previous commit|the commit before|at the start of this)\b", re.IGNORECASE)


def _prose() -> list[Path]:
    pages = [ROOT / "README.md", ROOT / "CHANGELOG.md"]
    pages += sorted(p for p in (ROOT / "docs").glob("*.md"))
    return pages


def test_the_readme_is_a_front_door():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 200, len(lines)
    first = "\n".join(lines[:12])
    assert "make demo" in first and "make test" in first   # the two commands come first


def test_no_wording_of_time_or_sessions():
    found = [f"{p.relative_to(ROOT)}:{i}: {m.group(0)!r}" for p in _prose()
             for i, line in enumerate(p.read_text().splitlines(), 1) for m in [STALE.search(line)] if m]
    assert not found, "\n".join(found)


def _code_strings(path: Path):
    """(line, text) of every string literal (docstrings, help texts, messages) and comment."""
    import ast
    import io
    import tokenize

    src = path.read_text()
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            yield node.lineno, node.value
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.COMMENT:
            yield tok.start[0], tok.string


def test_no_wording_of_time_in_the_code_s_strings_and_comments():
    packages = ("groundwork", "houses3k", "scanrl", "benchmark", "perf")
    files = [f for pkg in packages for f in sorted((ROOT / pkg).rglob("*.py"))]
    found = [f"{f.relative_to(ROOT)}:{line}: {m.group(0)!r}"
             for f in files for line, text in _code_strings(f) for m in [STALE.search(text)] if m]
    assert not found, "\n".join(found)


def test_the_code_check_reads_strings_and_comments(tmp_path):
    f = tmp_path / "m.py"
    f.write_text('"""Doc."""\nx = f"on {1} today\'s data"  # as of yesterday\n')
    assert [STALE.search(t).group(0) for _, t in _code_strings(f) if STALE.search(t)] == ["today's", "yesterday"]


def test_the_stale_wording_check_catches_it(tmp_path):
    assert STALE.search("as measured at the start of this session")
    assert STALE.search("Today's defaults") and STALE.search("the previous commit")
    assert not STALE.search("the current defaults, the commit 92761e8")


def test_every_docs_page_is_in_the_site_nav():
    nav = (ROOT / "mkdocs.yml").read_text()
    pages = {p.name for p in (ROOT / "docs").glob("*.md")}
    assert pages and all(name in nav for name in pages), sorted(n for n in pages if n not in nav)


def test_the_api_page_shows_config_defaults_and_roles_as_references():
    import griffe

    hooks = str(ROOT / "docs" / "hooks" / "options.py")
    ext = griffe.load_extensions(f"{hooks}:OptionDefaults", f"{hooks}:SphinxRoles")
    mod = griffe.load("houses3k.dataset", extensions=ext, search_paths=[str(ROOT)])
    out = mod["GenerateConfig"].members["out"]
    assert str(out.value) == "Path('out/houses3k')"   # the default, not option(...)
    env = griffe.load("scanrl.env", extensions=ext, search_paths=[str(ROOT)])
    doc = env["ScanEnv"].docstring.value
    assert ":class:" not in doc and ":meth:" not in doc
    assert '<autoref identifier="scanrl.config.EnvConfig" optional><code>scanrl.config.EnvConfig</code>' in doc
