"""py_trees -> BehaviorTree.CPP v4 XML: load -> export -> load keeps structure, node types and
ports; the Groot2 palette lists every registered node and passes its own model check."""

from __future__ import annotations

from pathlib import Path

import pytest

from bt_probe.bt.exporter import export_tree, palette_xml
from bt_probe.bt.loader import load_tree, type_name, validate
from bt_probe.bt.plugins import default_registry
from bt_probe.bt.ports import REQUIRED
from bt_probe.bt.xml_reader import parse_bytes
from bt_probe.cli import main as cli
from bt_probe.files.resources import data_dir

DATA = Path(__file__).parent / "data" / "trees"
FILES = sorted(data_dir("trees").glob("*.xml")) + sorted(DATA.glob("*.xml"))


def signature(node, depth: int = 0) -> list[tuple]:
    """(depth, type, kind, name, ports, subtree chain) for every loader-built node, in order."""
    meta = getattr(node, "bt_meta", None)
    out = []
    if meta is not None:
        out.append((depth, meta.type, meta.kind, node.name, dict(meta.ports), meta.subtree))
        depth += 1
    for child in node.children:
        out += signature(child, depth)
    return out


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_round_trip_keeps_structure_types_and_ports(path: Path, tmp_path: Path) -> None:
    first = load_tree(path)
    xml = export_tree(first.root)
    out = tmp_path / "exported.xml"
    out.write_text(xml)
    second = load_tree(out)
    assert second.main_id == first.main_id
    assert signature(second.root) == signature(first.root)
    # the exporter's output is a fixed point, and holds every SubTree once
    assert export_tree(second.root) == xml
    used = {s for *_, chain in signature(first.root) for s in chain}
    assert set(second.trees) == used | {first.main_id}
    assert validate([out]) == []


def test_export_writes_subtrees_with_their_remapping() -> None:
    xml = export_tree(load_tree(DATA / "groot2_style.xml").root)
    assert '<SubTree ID="LegStep" leg="{next_leg}"/>' in xml
    assert '<SubTree ID="Settle" name="settle" _autoremap="true"/>' in xml
    assert '<SubTree ID="Probe" leg="{leg}" foothold="primary"/>' in xml
    assert xml.count("<BehaviorTree ") == 4
    assert xml.startswith('<?xml version="1.0" encoding="UTF-8"?>\n<root BTCPP_format="4"')
    assert "_uid" not in xml and "editable" not in xml  # metadata is not carried over


def test_export_escapes_attribute_text(tmp_path: Path) -> None:
    src = tmp_path / "quotes.xml"
    src.write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="T">'
        '<GoalReached name="a &quot;quoted&quot; &amp; &lt;odd&gt; name"/>'
        "</BehaviorTree></root>"
    )
    out = tmp_path / "out.xml"
    out.write_text(export_tree(load_tree(src).root))
    assert load_tree(out).root.name == 'a "quoted" & <odd> name'


# -- the palette -----------------------------------------------------------------------


def test_palette_lists_every_registered_node_with_its_ports() -> None:
    registry = default_registry()
    root = parse_bytes(palette_xml(registry).encode(), "palette.xml")
    assert root.tag == "root" and root.attrs == {"BTCPP_format": "4"}
    [model] = root.children
    assert model.tag == "TreeNodesModel"
    entries = {e.attrs["ID"]: e for e in model.children}
    assert set(entries) == set(registry.names())
    for nt in registry:
        entry = entries[nt.name]
        assert entry.tag == nt.kind
        assert [p.attrs["name"] for p in entry.children] == [p.name for p in nt.ports]
        for port, el in zip(nt.ports, entry.children, strict=True):
            assert el.tag == f"{port.direction}_port"
            assert el.attrs["type"] == type_name(port.type)
            if port.default is REQUIRED:
                assert "default" not in el.attrs
            else:
                assert port.parse_literal(el.attrs["default"]) == port.default
            assert el.text.startswith(" ".join(port.description.split()))
    probe = entries["ProbeStep"].children[1]
    assert probe.attrs == {"name": "foothold", "type": "std::string", "default": "primary"}
    assert "(one of: primary, alternative)" in probe.text


def test_palette_passes_its_own_model_check(tmp_path: Path) -> None:
    text = palette_xml(default_registry())
    (tmp_path / "palette.xml").write_text(text)
    tree = '<BehaviorTree ID="T"><GoalReached/></BehaviorTree>'
    included = tmp_path / "included.xml"
    included.write_text(f'<root BTCPP_format="4"><include path="palette.xml"/>{tree}</root>')
    model = text[text.index("<TreeNodesModel>") : text.index("</root>")]
    pasted = tmp_path / "pasted.xml"
    pasted.write_text(f'<root BTCPP_format="4">{tree}{model}</root>')
    assert validate([included, pasted]) == []
    assert load_tree(included).main_id == "T"


def test_nodes_command(tmp_path: Path, capsys) -> None:
    assert cli.main(["nodes"]) == 0
    printed = capsys.readouterr().out
    assert printed == palette_xml(default_registry())
    out = tmp_path / "palette.xml"
    assert cli.main(["nodes", "-o", str(out)]) == 0
    assert out.read_text() == printed
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left behind
    assert cli.main(["nodes", "-o", str(out / "p.xml")]) == 2  # under a file: cannot be
    assert "cannot write" in capsys.readouterr().err
    assert out.read_text() == printed


def test_validate_command_ok(capsys) -> None:
    files = [str(p) for p in FILES]
    assert cli.main(["validate", *files]) == 0
    assert capsys.readouterr().out == f"ok: {len(files)} files\n"
