"""The README's commands and CI agree; the repository is complete on its own and documents itself."""

import os
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
# folders that are not the project's sources: version control, run outputs, build artefacts, caches
SKIP_DIRS = {
    ".git",
    "runs",
    "build",
    "dist",
    "__pycache__",
    ".pytest_cache",
    ".ruff_cache",
    ".mypy_cache",
    ".venv",
    "venv",
    ".tox",
    ".eggs",
    "node_modules",
}
OUTSIDE = "../" + "shared"  # spelled in two parts so that this file does not contain it


def readme_commands():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```(?:sh|bash|console)\n(.*?)```", text, re.S)
    return [
        line.strip() for line in blocks[0].splitlines() if line.strip() and not line.startswith("#")
    ]


def test_readme_opens_with_the_main_job_and_the_tests():
    cmds = readme_commands()
    assert len(cmds) == 2
    assert cmds[0].endswith("validate --scene real_dem")
    assert "pytest" in cmds[1] and ".[test]" in cmds[1]


def test_ci_runs_exactly_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    assert readme_commands()[1] in ci.splitlines()


# ------------------------------------------------------------------ complete on its own
def text_files():
    """Every text file of the repository (binary files and the folders in SKIP_DIRS left out)."""
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in SKIP_DIRS and not d.endswith(".egg-info")]
        for name in files:
            path = Path(folder) / name
            data = path.read_bytes()
            if b"\0" in data[:8192]:
                continue
            try:
                yield path, data.decode("utf-8")
            except UnicodeDecodeError:
                continue


def test_the_walk_sees_the_sources():
    seen = {p.relative_to(ROOT).as_posix() for p, _ in text_files()}
    for f in ("README.md", "psoba/cost.py", "docs/model.md", "docs/design.md", ".ci/run"):
        assert f in seen, f


def test_nothing_refers_to_a_path_outside_the_repository():
    offenders = sorted(
        p.relative_to(ROOT).as_posix() for p, text in text_files() if OUTSIDE in text
    )
    assert not offenders, (
        f"these files refer to {OUTSIDE}, which a clone of the repository does not have; "
        f"point them to docs/model.md or docs/design.md: {', '.join(offenders)}"
    )


# ------------------------------------------------------------------ the docs
MODEL_HEADINGS = (
    "# The planning model",
    "## Encoding",
    "## Smoothing",
    "## The cost",
    "### Fuel",
    "### Altitude",
    "### Collision",
    "### Manoeuvrability",
    "## Constraints and feasibility",
    "## The initial population",
    "## The optimisers",
    "### BA",
    "### DEBA",
    "### PSO:",
    "### PSOBA",
    "## Choices and why",
)
DESIGN_HEADINGS = (
    "# Design",
    "## Data flow",
    "## Frames and units",
    "## Scene files",
    "## The flight",
    "## Checks and the verdict",
    "## report.json",
    "## The Rerun recording",
    "## Gates, baselines and JUnit",
    "## Exit codes",
    "## Campaigns",
)


def headings(text: str) -> list[str]:
    """Markdown headings outside fenced code blocks."""
    out, fenced = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#{1,6} ", line):
            out.append(line.strip())
    return out


def test_docs_have_their_sections():
    for name, expected in (("model.md", MODEL_HEADINGS), ("design.md", DESIGN_HEADINGS)):
        text = (DOCS / name).read_text(encoding="utf-8")
        found = headings(text)
        for h in expected:
            assert any(f.startswith(h) for f in found), f"docs/{name} lacks a section '{h}'"
        assert len(text) > 10_000, f"docs/{name} is too short to document what it should"


def test_the_scene_schema_documents_every_key_of_the_built_in_scenes():
    text = re.sub(
        r"^```.*?^```", "", (DOCS / "design.md").read_text(encoding="utf-8"), flags=re.S | re.M
    )
    spans = re.findall(r"`([^`]+)`", text)
    documented = {w for s in spans for w in re.findall(r"\w+", s)}

    def keys(table):
        for k, v in table.items():
            yield k
            for sub in v if isinstance(v, list) else [v]:
                if isinstance(sub, dict):
                    yield from keys(sub)

    for f in sorted((ROOT / "psoba" / "scenes").glob("*.toml")):
        missing = sorted(set(keys(tomllib.loads(f.read_text(encoding="utf-8")))) - documented)
        assert not missing, f"docs/design.md does not document {missing} (used in {f.name})"


def _slug(heading: str) -> str:
    """The anchor GitHub gives a heading."""
    text = heading.lstrip("#").strip().lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def test_links_between_the_docs_resolve():
    pages = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]
    for page in pages:
        text = page.read_text(encoding="utf-8")
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target):
                continue  # a web address
            file, _, anchor = target.partition("#")
            dest = (page.parent / file).resolve() if file else page
            assert dest.is_file(), f"{page.name}: link to {target}: no such file"
            if anchor and dest.suffix == ".md":
                slugs = {_slug(h) for h in headings(dest.read_text(encoding="utf-8"))}
                assert anchor in slugs, f"{page.name}: link to {target}: no such section"


SECTION_REF = re.compile(r"(design|model)\.md`{0,2},? \(?\"([A-Z][^\"\n]{1,60})\"")


def test_named_sections_of_the_docs_exist():
    """A reference such as docs/design.md, "report.json" names a heading of that page (its start)."""
    names = {
        page: [h.lstrip("#").strip() for h in headings((DOCS / f"{page}.md").read_text("utf-8"))]
        for page in ("design", "model")
    }
    dead = sorted(
        f'{p.relative_to(ROOT).as_posix()}: {page}.md "{name}"'
        for p, text in text_files()
        for page, name in SECTION_REF.findall(text)
        if not any(h.startswith(name) for h in names[page])
    )
    assert not dead, f"these name a section the docs do not have: {dead}"


def test_nothing_points_at_an_issue_tracker():
    pattern = re.compile(r"\b(issue|ticket|bug) #?\d+|\bthe issue's\b", re.I)
    offenders = sorted(
        p.relative_to(ROOT).as_posix() for p, text in text_files() if pattern.search(text)
    )
    assert not offenders, f"the repository has no issue tracker to point at: {offenders}"
