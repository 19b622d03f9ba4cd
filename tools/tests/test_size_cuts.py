"""tools/size-cuts measures what the flash budget would cost by editing a copy of the
firmware: these tests keep its edits in step with the code they cut (no build needed)."""
import importlib.machinery
import importlib.util
import pathlib

import pytest

SCRIPT = pathlib.Path(__file__).resolve().parents[1] / "size-cuts"


def load_size_cuts():
    loader = importlib.machinery.SourceFileLoader("size_cuts", str(SCRIPT))
    spec = importlib.util.spec_from_loader("size_cuts", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


size_cuts = load_size_cuts()


@pytest.mark.parametrize("name", sorted(size_cuts.CUTS))
def test_each_cut_finds_its_text_and_changes_the_source(tmp_path, name):
    tree = size_cuts.copy_tree(tmp_path)
    files = {path for path, _ in size_cuts.CUTS[name][2]}
    before = {path: (tree / path).read_text() for path in files}
    size_cuts.apply(tree, [name])
    for path in files:
        assert (tree / path).read_text() != before[path], f"{name} left {path} as it was"


@pytest.mark.parametrize("label", sorted(size_cuts.COMBINED))
def test_combined_cuts_apply_together(tmp_path, label):
    tree = size_cuts.copy_tree(tmp_path)
    size_cuts.apply(tree, size_cuts.COMBINED[label][1])


def test_a_cut_whose_text_is_gone_stops_with_what_to_do(tmp_path):
    tree = size_cuts.copy_tree(tmp_path)
    size_cuts.apply(tree, ["lean_back"])
    with pytest.raises(SystemExit, match="update tools/size-cuts"):
        size_cuts.apply(tree, ["lean_back"])


def test_the_copy_leaves_the_tree_alone(tmp_path):
    original = (size_cuts.ROOT / size_cuts.KIN).read_text()
    tree = size_cuts.copy_tree(tmp_path)
    size_cuts.apply(tree, list(size_cuts.CUTS))
    assert (size_cuts.ROOT / size_cuts.KIN).read_text() == original
