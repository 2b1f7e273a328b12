"""References in code, tests and docs lead somewhere a reader of the repository can go:
no file that does not exist (MODEL.md), no tracker numbers ("issue 11"), and every
"docs/<name>.md section N" names a heading of that document."""

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SOURCES = sorted([*REPO.glob("granflow_cli/**/*.py"), *REPO.glob("tests/**/*.py"),
                  *REPO.glob("docs/*.md"), REPO / "README.md", REPO / "CONTRACTS.md",
                  *REPO.glob("configs/**/*.toml")])
THIS = Path(__file__).resolve()

#: Patterns that lead nowhere (spelled so that this file does not match itself).
NOWHERE = {
    "a developers' file that is not in the repository": re.compile(r"\bMODEL" r"\.md\b"),
    "a tracker number": re.compile(r"\b[Ii]ssues?\s+#?\d+|\bissue\s+#\d+"),
}
SECTION = re.compile(r"docs/(\w+)\.md,?\s+(?:sections?|§)\s*(\d+(?:\.\d+)?)"
                     r"((?:\s*(?:,|and)\s*\d+(?:\.\d+)?)*)")


def _texts():
    for path in SOURCES:
        if path.resolve() != THIS:
            yield path, path.read_text(encoding="utf-8")


def test_no_reference_leads_nowhere():
    found = [f"{path.relative_to(REPO)}:{text[:m.start()].count(chr(10)) + 1}: {m.group(0)!r} "
             f"({what})"
             for path, text in _texts() for what, pattern in NOWHERE.items()
             for m in pattern.finditer(text)]
    assert not found, "\n".join(found)


def _headings(doc):
    """Section numbers of the headings of docs/<doc>.md: "## 4. Velocity" -> "4"."""
    text = (REPO / "docs" / f"{doc}.md").read_text(encoding="utf-8")
    return set(re.findall(r"^#{2,4}\s+(\d+(?:\.\d+)*)\.?\s", text, flags=re.MULTILINE))


def test_every_cited_docs_section_exists():
    cited = []
    for path, text in _texts():
        for m in SECTION.finditer(text):
            numbers = [m.group(2)] + re.findall(r"\d+(?:\.\d+)?", m.group(3))
            cited += [(path, m.group(1), n) for n in numbers]
    assert len(cited) > 20  # the pattern finds the citations
    missing = [f"{path.relative_to(REPO)}: docs/{doc}.md section {n}" for path, doc, n in cited
               if n not in _headings(doc)]
    assert not missing, "\n".join(missing)
