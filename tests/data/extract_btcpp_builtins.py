"""Write tests/data/btcpp_4_10_builtins.json: BehaviorTree.CPP's built-in nodes, from its source.

Usage: python tests/data/extract_btcpp_builtins.py MIRROR [--rev REV] [-o OUT]

MIRROR is a BehaviorTree.CPP git repository (a bare mirror is enough: files are read with
`git show REV:path`). The built-ins are the `registerNodeType<Class>("Name", args...)` calls in
the `BehaviorTreeFactory` constructor of src/bt_factory.cpp (a call inside `#ifdef X` is kept
with `"only_if": "X"`). For each, the class's kind comes from its base classes (as BT.CPP's
`getType<T>()` decides it) and its ports from its `providedPorts()`, with `type` and `default`
as BT.CPP's `writeTreeNodesModelXML` prints them. The test suite reads only the JSON.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

FACTORY = "src/bt_factory.cpp"
#: Framework base classes -> the node kind, checked in the order BT.CPP's getType<T>() does.
KIND_BASES = (
    ("ActionNodeBase", "Action"),
    ("ConditionNode", "Condition"),
    ("SubTreeNode", "SubTree"),
    ("DecoratorNode", "Decorator"),
    ("ControlNode", "Control"),
)
#: C++ type as written in providedPorts() -> as BT::demangle() prints it in a TreeNodesModel.
DEMANGLED = {
    "": "BT::AnyTypeAllowed",  # InputPort("x") without a type
    "AnyTypeAllowed": "BT::AnyTypeAllowed",
    "BT::AnyTypeAllowed": "BT::AnyTypeAllowed",
    "std::string": "std::string",
    "unsigned": "unsigned int",
    "unsigned int": "unsigned int",
    "int": "int",
    "double": "double",
    "float": "float",
    "bool": "bool",
    "NodeStatus": "BT::NodeStatus",
    "BT::NodeStatus": "BT::NodeStatus",
    "BT::Any": "BT::Any",
    "Any": "BT::Any",
}
PORT_CALL = re.compile(r"\b(?:BT::)?(InputPort|OutputPort|BidirectionalPort)\b\s*")
DIRECTIONS = {"InputPort": "input", "OutputPort": "output", "BidirectionalPort": "inout"}


class Git:
    """Files of one revision of a git repository (bare or not)."""

    def __init__(self, repo: Path, rev: str) -> None:
        self.repo, self.rev = repo, rev

    def run(self, *args: str) -> str:
        return subprocess.run(
            ["git", "-C", str(self.repo), *args], check=True, capture_output=True, text=True
        ).stdout

    def show(self, path: str) -> str:
        return self.run("show", f"{self.rev}:{path}")

    def files(self, *dirs: str) -> list[str]:
        return self.run("ls-tree", "-r", "--name-only", self.rev, *dirs).split()


def strip_comments(text: str) -> str:
    """C++ source without // and /* */ comments (string literals kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(text[i : j + 1])
            i = j + 1
        elif text.startswith("//", i):
            while i < n and text[i] != "\n":
                i += 1
        elif text.startswith("/*", i):
            end = text.find("*/", i + 2)
            i = n if end < 0 else end + 2
        else:
            out.append(c)
            i += 1
    return "".join(out)


def matching(text: str, start: int, open_: str = "(", close: str = ")") -> int:
    """Index just past the bracket that closes the one at `start` (strings skipped)."""
    depth, i = 0, start
    while i < len(text):
        c = text[i]
        if c == '"':
            i += 1
            while text[i] != '"':
                i += 2 if text[i] == "\\" else 1
        elif c == open_:
            depth += 1
        elif c == close:
            depth -= 1
            if depth == 0:
                return i + 1
        i += 1
    raise ValueError(f"unbalanced {open_}{close} at {start}")


def split_args(text: str) -> list[str]:
    """Top-level comma-separated arguments of a call's argument text."""
    args, depth, cur, i = [], 0, [], 0
    while i < len(text):
        c = text[i]
        if c == '"':
            j = i + 1
            while text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            cur.append(text[i : j + 1])
            i = j + 1
            continue
        if c in "(<{[":
            depth += 1
        elif c in ")>}]":
            depth -= 1
        if c == "," and depth == 0:
            args.append("".join(cur).strip())
            cur = []
        else:
            cur.append(c)
        i += 1
    if "".join(cur).strip():
        args.append("".join(cur).strip())
    return args


def string_value(expr: str) -> str | None:
    """The value of adjacent C++ string literals ("a" "b" -> "ab"), or None if not a literal."""
    parts = re.findall(r'"((?:[^"\\]|\\.)*)"', expr)
    if not parts or re.sub(r'"(?:[^"\\]|\\.)*"', "", expr).strip():
        return None
    return "".join(parts).encode().decode("unicode_escape")


def default_text(expr: str) -> str:
    """A default value as BT.CPP's defaultValueString prints it."""
    text = string_value(expr)
    if text is not None:
        return text
    expr = expr.strip()
    m = re.fullmatch(r"(?:BT::)?NodeStatus::(\w+)", expr)
    if m:
        return m.group(1)
    return expr


@dataclass
class ClassInfo:
    name: str
    bases: list[str]
    template: str  # the template parameter list, e.g. "size_t NUM_CASES", or ""
    file: str
    body: str  # the class body (between its braces)


def classes(git: Git) -> dict[str, ClassInfo]:
    """Every class declared in the library's headers, by name."""
    found: dict[str, ClassInfo] = {}
    head = re.compile(
        r"(?:template\s*<(?P<tpl>[^>]*)>\s*)?\bclass\s+(?:BTCPP_EXPORT\s+)?(?P<name>\w+)"
        r"\s*(?:final\s*)?:\s*(?P<bases>[^{;]+)\{"
    )
    for path in git.files("include/behaviortree_cpp"):
        if not path.endswith((".h", ".hpp")):
            continue
        text = strip_comments(git.show(path))
        for m in head.finditer(text):
            bases = [
                re.sub(r"^(public|protected|private)\s+", "", b.strip()).split("<")[0]
                for b in m.group("bases").split(",")
            ]
            body_start = m.end() - 1
            body = text[body_start : matching(text, body_start, "{", "}")]
            found.setdefault(
                m.group("name"),
                ClassInfo(m.group("name"), bases, (m.group("tpl") or "").strip(), path, body),
            )
    return found


def kind_of(name: str, known: dict[str, ClassInfo]) -> str:
    ancestors, todo = set(), [name]
    while todo:
        cur = todo.pop().split("::")[-1]
        if cur in ancestors:
            continue
        ancestors.add(cur)
        if cur in known:
            todo.extend(known[cur].bases)
    for base, kind in KIND_BASES:
        if base in ancestors:
            return kind
    raise ValueError(f"{name}: cannot tell its kind from its bases")


def registrations(git: Git) -> list[dict[str, str]]:
    """The registerNodeType calls of the BehaviorTreeFactory constructor, in order."""
    text = strip_comments(git.show(FACTORY))
    m = re.search(r"BehaviorTreeFactory::BehaviorTreeFactory\(\)[^{]*\{", text)
    if m is None:
        raise ValueError(f"{FACTORY}: no BehaviorTreeFactory constructor")
    body = text[m.end() - 1 : matching(text, m.end() - 1, "{", "}")]
    out: list[dict[str, str]] = []
    condition: list[str] = []
    call = re.compile(r"registerNodeType\s*<(?P<type>[^;]*?)>\s*\((?P<args>[^;]*)\)\s*;")
    for line in body.splitlines():
        line = line.strip()
        if line.startswith("#if"):
            directive, _, expr = line.partition(" ")
            expr = expr.strip()
            if directive == "#ifdef":
                expr = f"defined({expr})"
            elif directive == "#ifndef":
                expr = f"!defined({expr})"
            condition.append(expr)
            continue
        if line.startswith(("#else", "#elif")):
            raise ValueError(f"{FACTORY}: {line!r} in the constructor is not handled")
        if line.startswith("#endif"):
            condition.pop()
            continue
        for c in call.finditer(line):
            args = split_args(c.group("args"))
            name = string_value(args[0])
            if name is None:
                raise ValueError(f"{FACTORY}: cannot read the name in {c.group(0)}")
            entry = {"name": name, "cpp_type": c.group("type").strip()}
            if args[1:]:
                entry["args"] = ", ".join(args[1:])
            if condition:
                entry["only_if"] = " && ".join(condition)
            out.append(entry)
    return out


def constants(text: str) -> dict[str, str]:
    """`static constexpr const char* NAME = "value";` declarations of a source text."""
    pattern = r"constexpr\s+const\s+char\s*\*\s*(\w+)\s*=\s*(\"[^\"]*\")\s*;"
    return {name: string_value(value) or "" for name, value in re.findall(pattern, text)}


def provided_ports_body(info: ClassInfo, git: Git, sources: list[str]) -> str | None:
    """The body of `providedPorts()` of a class: inline in the class, else defined outside
    (in its header or a source file); None if the class declares none."""
    inline = re.search(r"static\s+(?:BT::)?PortsList\s+providedPorts\s*\(\s*\)\s*\{", info.body)
    if inline:
        return info.body[inline.end() - 1 : matching(info.body, inline.end() - 1, "{", "}")]
    if not re.search(r"providedPorts\s*\(\s*\)\s*;", info.body):
        return None
    outside = re.compile(
        r"(?:BT::)?PortsList\s+(?:BT::)?" + info.name + r"\s*(?:<[^>]*>)?\s*::\s*providedPorts"
        r"\s*\(\s*\)\s*\{"
    )
    for path in [info.file, *sources]:
        text = strip_comments(git.show(path))
        m = outside.search(text)
        if m:
            return text[m.end() - 1 : matching(text, m.end() - 1, "{", "}")]
    raise ValueError(f"{info.name}: providedPorts() declared but not found")


def template_bindings(info: ClassInfo, cpp_type: str) -> dict[str, str]:
    """Template parameter -> argument, e.g. {"NUM_CASES": "3"} for SwitchNode<3>."""
    if "<" not in cpp_type or not info.template:
        return {}
    args = split_args(cpp_type[cpp_type.index("<") + 1 : cpp_type.rindex(">")])
    params = [p.split("=")[0].split()[-1] for p in split_args(info.template)]
    return dict(zip(params, args, strict=False))


def parse_ports(body: str, consts: dict[str, str], tpl: dict[str, str]) -> list[dict[str, str]]:
    """The ports a providedPorts() body declares, in source order."""
    ports: list[dict[str, str]] = []
    loops = _loop_names(body, tpl)
    for m in PORT_CALL.finditer(body):
        i = m.end()
        cpp_type = ""
        if i < len(body) and body[i] == "<":
            end = matching(body, i, "<", ">")
            cpp_type = body[i + 1 : end - 1].strip()
            i = end
        while body[i].isspace():
            i += 1
        if body[i] != "(":
            continue  # a mention, not a call
        end = matching(body, i)
        args = split_args(body[i + 1 : end - 1])
        cpp_type = tpl.get(cpp_type, cpp_type)
        name_expr = args[0]
        names = [string_value(name_expr) or consts.get(name_expr, "")]
        if name_expr in loops:
            names = loops[name_expr]
        if not all(names):
            raise ValueError(f"cannot read the port name {name_expr!r}")
        default = description = None
        if len(args) == 3:
            default, description = default_text(args[1]), string_value(args[2])
        elif len(args) == 2:
            description = string_value(args[1])
        for name in names:
            port = {
                "name": name,
                "direction": DIRECTIONS[m.group(1)],
                "cpp_type": cpp_type,
                "type": DEMANGLED.get(cpp_type, cpp_type),
            }
            if default is not None:
                port["default"] = default
            if description:
                port["description"] = description
            ports.append(port)
    ports += _port_info_ports(body)
    return ports


def _loop_names(body: str, tpl: dict[str, str]) -> dict[str, list[str]]:
    """Port names built in a counting loop, as SwitchNode's
    `for(unsigned i = 1; i <= NUM_CASES; i++) { auto key = std::string("case_") +
    std::to_string(i); ... }` -> {"key": ["case_1", ..., "case_N"]}."""
    loop = re.search(
        r"for\s*\(\s*\w+\s+(\w+)\s*=\s*(\d+)\s*;\s*\1\s*<=\s*(\w+)\s*;[^)]*\)\s*\{"
        r"\s*auto\s+(\w+)\s*=\s*std::string\(\s*\"([^\"]*)\"\s*\)\s*\+\s*std::to_string\(\s*\1\s*\)",
        body,
    )
    if not loop:
        return {}
    first, last = int(loop.group(2)), loop.group(3)
    count = int(tpl.get(last, last))
    return {loop.group(4): [f"{loop.group(5)}{k}" for k in range(first, count + 1)]}


def _port_info_ports(body: str) -> list[dict[str, str]]:
    """Ports built by hand, as SubTreeNode's `auto port = PortInfo(PortDirection::INPUT,
    typeid(bool), ...); port.setDefaultValue(false); ... return { { "_autoremap", port } };`."""
    out = []
    for m in re.finditer(
        r"auto\s+(\w+)\s*=\s*PortInfo\(\s*PortDirection::(\w+)\s*,\s*typeid\(([^)]*)\)", body
    ):
        var = m.group(1)
        name = re.search(r"\{\s*(\"[^\"]*\")\s*,\s*" + var + r"\s*\}", body)
        if name is None:
            continue
        port = {
            "name": string_value(name.group(1)) or "",
            "direction": m.group(2).lower(),
            "cpp_type": m.group(3).strip(),
            "type": DEMANGLED.get(m.group(3).strip(), m.group(3).strip()),
        }
        default = re.search(var + r"\.setDefaultValue\(([^;]*)\)\s*;", body)
        if default:
            port["default"] = default_text(default.group(1))
        description = re.search(var + r"\.setDescription\(([^;]*)\)\s*;", body)
        if description and string_value(description.group(1)):
            port["description"] = string_value(description.group(1)) or ""
        out.append(port)
    return out


def extract(git: Git) -> dict[str, object]:
    known = classes(git)
    sources = [p for p in git.files("src") if p.endswith(".cpp")]
    nodes = []
    for reg in registrations(git):
        cls = reg["cpp_type"].split("<")[0].strip().split("::")[-1]
        info = known.get(cls)
        if info is None:
            raise ValueError(f"{reg['name']}: no class {cls} in the headers")
        ports: list[dict[str, str]] = []
        holder: ClassInfo | None = info
        while holder is not None:  # a class without providedPorts() inherits its base's
            body = provided_ports_body(holder, git, sources)
            if body is not None:
                consts = constants(holder.body) | constants(body)
                ports = parse_ports(body, consts, template_bindings(holder, reg["cpp_type"]))
                break
            holder = next((known[b] for b in holder.bases if b in known), None)
        node: dict[str, object] = {
            "name": reg["name"],
            "kind": kind_of(cls, known),
            "class": reg["cpp_type"],
            "header": info.file,
            "ports": ports,
        }
        for extra in ("args", "only_if"):
            if extra in reg:
                node[extra] = reg[extra]
        nodes.append(node)
    version = re.search(r"<version>([^<]+)</version>", git.show("package.xml"))
    commit = git.run("rev-parse", git.rev).strip()
    return {
        "note": (
            'BehaviorTree.CPP built-in nodes: the registerNodeType<...>("Name") calls of the '
            f"BehaviorTreeFactory constructor in {FACTORY}; each node's kind from its class's "
            "bases and its ports from its providedPorts() (include/behaviortree_cpp/**, "
            "src/**), type and default as writeTreeNodesModelXML prints them. Nodes with "
            "only_if are registered only when that preprocessor condition holds. Written by "
            "tests/data/extract_btcpp_builtins.py."
        ),
        "btcpp_version": version.group(1) if version else "",
        "commit": commit,
        "source_files": [FACTORY, *sorted({str(n["header"]) for n in nodes})],
        "nodes": nodes,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mirror", type=Path, help="a BehaviorTree.CPP git repository")
    parser.add_argument("--rev", default="HEAD", help="the revision to read (default HEAD)")
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        default=Path(__file__).with_name("btcpp_4_10_builtins.json"),
        help="where to write the JSON",
    )
    args = parser.parse_args(argv)
    data = extract(Git(args.mirror, args.rev))
    args.output.write_text(json.dumps(data, indent=2) + "\n")
    nodes = data["nodes"]
    assert isinstance(nodes, list)
    print(f"wrote {args.output}: {len(nodes)} nodes", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
