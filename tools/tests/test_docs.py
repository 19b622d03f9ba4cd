"""The documentation's own checks: the README's size, every relative link and anchor, and
the generated files (docs/benchmarks.md, docs/images/wiring.svg) against their generators."""
import importlib.machinery
import importlib.util
import json
import pathlib
import re
import xml.etree.ElementTree as ElementTree

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
README_MAX_BYTES = 8 * 1024
DOCUMENTS = sorted([ROOT / "README.md", ROOT / "CHANGELOG.md", ROOT / "host" / "README.md",
                    *(ROOT / "docs").rglob("*.md")])
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
EXTERNAL = ("http://", "https://", "mailto:")


def load_script(relative):
    """A generator script without a .py suffix, imported as a module."""
    path = ROOT / relative
    loader = importlib.machinery.SourceFileLoader(path.name.replace("-", "_"), str(path))
    spec = importlib.util.spec_from_loader(loader.name, loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def prose(text):
    """The text without code: fenced blocks, indented blocks and inline code spans."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    text = "\n".join(line for line in text.splitlines() if not line.startswith("    "))
    return re.sub(r"`[^`\n]*`", "", text)


def slug(heading):
    """GitHub's anchor of a heading."""
    words = re.sub(r"[^\w\- ]", "", heading.replace("`", "").strip().lower())
    return words.replace(" ", "-")


def anchors(path):
    text = re.sub(r"^```.*?^```", "", path.read_text(encoding="utf-8"), flags=re.S | re.M)
    return {slug(match) for match in re.findall(r"^#{1,6} +(.+?) *$", text, flags=re.M)}


def links(path):
    for target in LINK.findall(prose(path.read_text(encoding="utf-8"))):
        if not target.startswith(EXTERNAL):
            yield target


def test_readme_is_at_most_8_kb():
    assert (ROOT / "README.md").stat().st_size <= README_MAX_BYTES


def test_the_documents_are_found():
    names = {path.relative_to(ROOT).as_posix() for path in DOCUMENTS}
    for page in ("protocol", "hardware", "host", "firmware", "kinematics", "simulator",
                 "architecture", "benchmarks"):
        assert f"docs/{page}.md" in names


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda path: path.relative_to(ROOT).as_posix())
def test_every_relative_link_resolves(document):
    broken = []
    for target in links(document):
        file_part, _, anchor = target.partition("#")
        destination = (document.parent / file_part).resolve() if file_part else document
        if not destination.exists():
            broken.append(f"{target}: no such file")
        elif anchor and (destination.suffix != ".md" or anchor not in anchors(destination)):
            broken.append(f"{target}: no heading #{anchor}")
    assert not broken, f"{document.relative_to(ROOT)}: " + "; ".join(broken)


def test_the_link_check_sees_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Title\n\n[ok](#title) [gone](missing.md) [bad](#nowhere) `[code](x.md)`\n")
    assert list(links(page)) == ["#title", "missing.md", "#nowhere"]
    assert anchors(page) == {"title"}


def test_slugs_follow_github():
    assert slug("Quick start with hardware") == "quick-start-with-hardware"
    assert slug("Host software (`huepick`)") == "host-software-huepick"
    assert slug("Kinematics (`firmware/lib/kinematics`)") == "kinematics-firmwarelibkinematics"


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda path: path.relative_to(ROOT).as_posix())
def test_no_document_speaks_of_the_project_bookkeeping(document):
    words = re.findall(r"\b(issues?|owners?|reviews?|reviewers?)\b",
                       document.read_text(encoding="utf-8"), flags=re.I)
    assert not words


def test_benchmarks_page_is_what_the_benchmark_files_give():
    render = load_script("tools/docs/render-benchmarks")
    assert (ROOT / "docs" / "benchmarks.md").read_text(encoding="utf-8") == render.render(), \
        "run tools/docs/render-benchmarks"


def test_every_benchmark_file_holds_json_lines():
    files = sorted((ROOT / "docs" / "benchmarks").glob("*.jsonl"))
    assert files
    for path in files:
        records = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
        assert records and all(isinstance(record, dict) for record in records), path.name


def test_an_unknown_benchmark_file_is_listed_whole(tmp_path):
    render = load_script("tools/docs/render-benchmarks")
    (tmp_path / "bench-new.jsonl").write_text('{"bench":"frames","fps":123.5,"ok":true}\n')
    page = render.render(tmp_path)
    assert "## `bench-new`" in page
    assert '`fps` 123.5' in page and '`ok` true' in page


def test_a_known_record_becomes_a_table_row(tmp_path):
    render = load_script("tools/docs/render-benchmarks")
    record = {"bench": "firmware_memory", "format": "fixed", "flash_bytes": 20000, "flash_budget": 28672,
              "static_ram_bytes": 900, "ram_budget": 1024, "stack_peak_bytes": 500,
              "ram_free_at_peak": 648, "within_budget": True}
    (tmp_path / "bench-avr.jsonl").write_text(json.dumps(record) + "\n")
    page = render.render(tmp_path)
    assert "| fixed | 20,000 B | 28,672 B | 900 B | 1,024 B | 500 B | 648 B | yes |" in page
    assert "Other results" not in page


def test_wiring_picture_is_what_the_script_draws():
    draw = load_script("tools/docs/draw-wiring")
    assert (ROOT / "docs" / "images" / "wiring.svg").read_text(encoding="utf-8") == draw.draw(), \
        "run tools/docs/draw-wiring"


def test_wiring_picture_shows_every_connection():
    draw = load_script("tools/docs/draw-wiring")
    svg = ElementTree.fromstring(draw.draw())
    texts = [element.text for element in svg.iter("{http://www.w3.org/2000/svg}text")]
    for uno_pin, pca_pin, _ in draw.LOGIC_WIRES:
        assert uno_pin in texts and pca_pin in texts
    assert [(uno, pca) for uno, pca, _ in draw.LOGIC_WIRES] == [
        ("GND", "GND"), ("A5", "SCL"), ("A4", "SDA"), ("5V", "VCC")]
    for channel, servo in enumerate(draw.SERVOS):
        assert f"servo {channel}: {servo}" in texts
    assert [label for label, _ in draw.SERVO_LEAD_COLORS] == ["GND", "V+", "PWM"]
    assert any("1000 µF" in text for text in texts)
    assert any("fuse" in text for text in texts)
