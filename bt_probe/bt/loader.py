"""Load BehaviorTree.CPP v4 XML (as Groot2 saves it) into a py_trees tree, checking it first.

What a file may hold:

- `<root BTCPP_format="4" [main_tree_to_execute="ID"]>`; any other (or no) format is an error.
- Several `<BehaviorTree ID>`, each with exactly one root node. A `<BehaviorTree>` that is
  the only element of its `<root>` may leave out its ID: it is `BehaviorTree_<n>` (n counting
  such trees from 0), as in BT.CPP.
- Names as BT.CPP 4.10 checks them (xml_parsing.cpp `validateModelName`, basic_types.cpp
  `findForbiddenChar`): a BehaviorTree or SubTree ID is not `Root`/`root`, holds no space,
  control character or any of `< > & " ' / \\ : * ? | .`, and is not a registered node type's
  name; a TreeNodesModel SubTree port name (`validatePortName`) is not reserved, does not start
  with a digit and holds none of those characters; two SubTrees in one tree may not have the
  same `name` (BT.CPP: "Duplicate SubTree path").
- `<include path="..."/>`, relative to the including file (missing files and include cycles
  are errors at the include's line; a file reached twice by different routes is read once).
- At most one `<TreeNodesModel>` per file. Its entries are checked against the registry: an
  unknown node, a kind, port, direction, type or default that contradicts the registry's
  declaration is an error. `<SubTree ID>` entries declare a subtree's ports: defaults fill in
  ports a `<SubTree>` element leaves out, ports without a default must be remapped.
- Nodes by their registered tag (`<ProbeStep leg="{leg}"/>`), or the v3 explicit form
  `<Action ID="ProbeStep" .../>` (also Condition, Control, Decorator).
- `<SubTree ID="X" port="{parent_key}" other="literal" same="{=}" _autoremap="true"/>`.
- Comments, and Groot2/BT.CPP metadata attributes (`editable`, `_fullpath`, `_uid`,
  `_description`), which are ignored.

BT.CPP scripting: `<Script code>`, `<ScriptCondition code>`, `<Precondition if else>` and
the pre/post-condition attributes (`_skipIf`, `_successIf`, `_failureIf`, `_while`,
`_onSuccess`, `_onFailure`, `_onHalted`, `_post`) on any node or `<SubTree>`. Literal scripts
are parsed here (`bt_probe.bt.script`; an error is `file:line: attribute: column N: ...`), and
their variables are scoped like `{key}` ports (`@key`: the main tree's). Conditions are
installed by `bt_probe.bt.conditions`.

Ports and types (xml_parsing.cpp `createNodeFromXML`): `port="{=}"` is the entry named like
the port; a registry default written `{key}` or `{=}` is a blackboard reference, scoped like
a written one. Each `{key}` a port names declares that entry; the first port on an entry
gives it its type (none for an untyped port: `AnyTypeAllowed`, `AnyValue`, or one of
`UNTYPED_PORTS`). A later typed port of another type is a load error naming both nodes and
lines, unless the entry is a std::string (a string converts to any type when read). At run
time `PortedBehaviour.set_port` keeps the entry's type (`bt_probe.bt.ports.check_entry_write`,
BT.CPP's `Blackboard::set`). A `<SubTree>` may remap a key nothing inside uses.

Refused with a "not supported" error, never ignored: v3's `__shared_blackboard` and
`<SubTreePlus>`, `ros_pkg` includes, and any other attribute starting with `_`.

Main tree: `main` (the argument), else `main_tree_to_execute`, else the one obvious tree: the
only `<BehaviorTree>` of the file given (or, if it has none, of all files read), else the only
one of those that no `<SubTree>` uses. Anything else ("no main tree among several") is an error.

SubTree scoping (BT.CPP gives every SubTree instance its own blackboard) is done at load time
by rewriting keys. Inside an expanded instance, a `{port}` the `<SubTree>` element remaps to
`{parent_key}` becomes the parent's key; a port given a literal becomes that literal (and is
type-checked against the ports it reaches; an error names the `<SubTree>` line); with
`_autoremap="true"` every key not starting with `_` maps to the same name in the parent; every
other key is private to the instance: `_s<N>_<ID>__<key>`, N numbering SubTree instances in
tree order. (The form is a valid `{key}` for `bt_probe.bt.ports`, which allows only identifiers.)
Each instance is a pass-through `SubTreeNode` decorator whose `bt_meta.kind` is "SubTree".

Every behaviour built gets `bt_meta` (`NodeMeta`: type, kind, ports as written after key
remapping, the chain of SubTree IDs it sits in, file, line) and `bt_local_ports` (its ports as
written in its own tree, before remapping; the exporter writes these back).

`validate(paths)` reports every problem (one `TreeError` each, `file:line: message`);
`load_tree` runs the same checks and raises the first.
"""

from __future__ import annotations

import difflib
import os
import re
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees
from py_trees.common import Status

from bt_probe.bt.builtins.skipping import clear_skipped, mark_skipped, was_skipped
from bt_probe.bt.conditions import BoundScript, install_conditions
from bt_probe.bt.ports import (
    ALLOWED_PORT_NAMES,
    POST_CONDITIONS,
    PRE_CONDITIONS,
    REQUIRED,
    RESERVED_ATTRIBUTES,
    SAME_NAME,
    TYPE_NAMES,
    AnyTypeAllowed,
    AnyValue,
    Port,
    PortError,
    blackboard_reference,
    name_problem,
    root_reference,
    type_name,
)
from bt_probe.bt.registry import NodeMeta, NodeType, Registry
from bt_probe.bt.script import Script, ScriptError, parse_script
from bt_probe.bt.script_env import BlackboardEnvironment, KeyResolver, Literal
from bt_probe.bt.xml_reader import Element, TreeError, parse_file
from bt_probe.errors import BtProbeError

__all__ = [
    "MAX_NODES",
    "LoadedTree",
    "SubTreeNode",
    "TreeError",
    "load_tree",
    "type_aliases",
    "type_name",
    "validate",
]

#: A tree may expand (through its SubTrees) to at most this many nodes...
MAX_NODES = 10_000
#: ...and checking all the trees of one file may visit at most this many.
MAX_TOTAL_NODES = 50_000

EXPLICIT_TAGS = ("Action", "Condition", "Control", "Decorator")
MODEL_TAGS = (*EXPLICIT_TAGS, "SubTree")
#: Attributes Groot2 / BT.CPP write as metadata: accepted anywhere and ignored.
METADATA_ATTRS = frozenset({"editable", "_fullpath", "_uid", "_description"})
#: BT.CPP's pre/post-condition scripts (`bt_probe.bt.conditions`).
SCRIPT_ATTRS = (*PRE_CONDITIONS, *POST_CONDITIONS)
#: The ports that hold a script, by node type: parsed at load time when literal.
SCRIPT_PORTS: dict[str, tuple[str, ...]] = {
    "Script": ("code",),
    "ScriptCondition": ("code",),
    "Precondition": ("if",),
}
#: BT.CPP v4 built-ins, to tell "not supported" from "unknown" when the registry lacks one.
BTCPP_BUILTINS = frozenset(
    {
        "Precondition",
        "ScriptCondition",
        "Script",
        "TryCatch",
        "AsyncFallback",
        "AsyncSequence",
        "AlwaysFailure",
        "AlwaysSuccess",
        "SetBlackboard",
        "UnsetBlackboard",
        "Sleep",
        "WasEntryUpdated",
        "Sequence",
        "SequenceWithMemory",
        "ReactiveSequence",
        "Fallback",
        "ReactiveFallback",
        "Parallel",
        "ParallelAll",
        "IfThenElse",
        "WhileDoElse",
        "Switch2",
        "Switch3",
        "Switch4",
        "Switch5",
        "Switch6",
        "ManualSelector",
        "Inverter",
        "ForceSuccess",
        "ForceFailure",
        "Repeat",
        "RetryUntilSuccessful",
        "KeepRunningUntilFailure",
        "Timeout",
        "Delay",
        "RunOnce",
        "SkipUnlessUpdated",
        "WaitValueUpdate",
        "LoopInt",
        "LoopBool",
        "LoopDouble",
        "LoopString",
        "EntryUpdatedAction",
        "EntryUpdatedDecorator",
        "SubTreePlus",
    }
)
#: Ports that name a blackboard entry by its bare name (BT.CPP's `output_key="the_answer"`):
#: inside a SubTree the name is rewritten like a `{key}`, so SubTree scoping holds for them.
KEY_NAME_PORTS = frozenset(
    {
        ("SetBlackboard", "output_key"),
        ("UnsetBlackboard", "key"),
        ("WasEntryUpdated", "entry"),
        ("SkipUnlessUpdated", "entry"),
        ("WaitValueUpdate", "entry"),
    }
)
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_ROOT_ATTRS = ("BTCPP_format", "main_tree_to_execute")
_BOOL_TEXT = {"true": True, "1": True, "false": False, "0": False}

#: Ports BT.CPP declares untyped (`InputPort<>()`, `BT::Any`) that bt_probe declares with a
#: Python type: they meet an entry of any type, as in BT.CPP.
UNTYPED_PORTS = frozenset(
    {
        ("SetBlackboard", "value"),
        ("SetBlackboard", "output_key"),
        ("ScriptCondition", "code"),
        ("LoopInt", "queue"),
        ("LoopBool", "queue"),
        ("LoopDouble", "queue"),
        ("LoopString", "queue"),
        ("WasEntryUpdated", "entry"),
        ("SkipUnlessUpdated", "entry"),
        ("WaitValueUpdate", "entry"),
        ("EntryUpdatedAction", "entry"),
        ("EntryUpdatedDecorator", "entry"),
    }
)
#: BehaviorTree / SubTree IDs BT.CPP reserves (`validateModelName`).
RESERVED_IDS = ("Root", "root")
_ALLOWED_IDS = (
    "an ID is not Root or root and holds no space, control character or any of "
    "< > & \" ' / \\ : * ? | ."
)
#: Entry types any port may meet: untyped (None) and BT::Any.
_OPEN = (None, AnyValue)


def type_aliases(kind: type) -> tuple[str, ...]:
    return TYPE_NAMES.get(kind, (type_name(kind),))


def _model_type(text: str) -> type | None:
    text = text.strip()
    for kind, names in TYPE_NAMES.items():
        if text in names:
            return kind
    return None


def _default_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


class SubTreeNode(py_trees.decorators.Decorator):
    """One instance of a `<SubTree>`: passes its child's status through unchanged.

    `subtree_id` is the BehaviorTree it expands; `bt_local_ports` the remapping as written
    (plus TreeNodesModel defaults); `autoremap` its `_autoremap`; `key_prefix` the prefix of
    the keys private to this instance.
    """

    def __init__(
        self,
        name: str,
        child: py_trees.behaviour.Behaviour,
        subtree_id: str = "",
        autoremap: bool = False,
        key_prefix: str = "",
    ) -> None:
        super().__init__(name=name, child=child)
        self.subtree_id = subtree_id
        self.autoremap = autoremap
        self.key_prefix = key_prefix

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        clear_skipped(self)
        yield from super().tick()

    def update(self) -> Status:
        if was_skipped(self.decorated):
            return mark_skipped(self)
        return self.decorated.status


@dataclass
class LoadedTree:
    """A loaded tree: the py_trees root, the main tree's ID, the files read, the trees by ID."""

    root: py_trees.behaviour.Behaviour
    main_id: str
    files: list[Path]
    trees: dict[str, Element]
    #: The blackboard entries the main tree's ports declare (keys after SubTree renaming), with
    #: the type each was declared with (None: untyped), as BT.CPP creates them at load time.
    entries: dict[str, type | None] = field(default_factory=dict)


# -- internal structures ------------------------------------------------------------------


@dataclass
class _TreeDef:
    id: str
    element: Element
    file_index: int
    ok: bool = True  # has exactly one root node

    @property
    def body(self) -> Element | None:
        return self.element.children[0] if self.ok else None


@dataclass
class _ModelPort:
    name: str
    direction: str
    type: str | None
    default: str | None
    line: int


@dataclass
class _Model:
    tag: str
    id: str
    element: Element
    ports: dict[str, _ModelPort] = field(default_factory=dict)


@dataclass(frozen=True)
class _Entry:
    """A blackboard entry of the tree being expanded: the first port declared on it."""

    type: type | None  # None: untyped (its first write at run time gives it its type)
    node: str
    port: str
    file: str
    line: int
    shown: str  # the key as that port's element wrote it


def _shown_key(el: Element, port: str) -> str:
    text = el.attrs.get(port)
    return text.strip() if text is not None else f"(the default of '{port}')"


@dataclass(frozen=True)
class _Value:
    """A port value after remapping: `{key}` text, or a literal and where it was written."""

    text: str
    origin: tuple[str, int] | None = None  # the <SubTree> element a literal came from
    what: str = ""  # e.g. SubTree 'X' port 'p'="v"


@dataclass
class _Scope:
    parent: _Scope | None
    remap: dict[str, _Value]
    autoremap: bool
    prefix: str
    path: tuple[str, ...]  # tree IDs from the main tree down to this instance's tree

    def resolve(self, key: str) -> _Value:
        if self.parent is None:
            return _Value("{" + key + "}")
        if key in self.remap:
            return self.remap[key]
        if self.autoremap and not key.startswith("_"):
            return self.parent.resolve(key)
        return _Value("{" + self.prefix + key + "}")


def _script_keys(scope: _Scope) -> KeyResolver:
    """How a script's variables in `scope` become blackboard keys (`@name`: the main tree's)."""

    def resolve(name: str, root: bool) -> str | Literal:
        if root:
            return name
        text = scope.resolve(name).text
        key = blackboard_reference(text) if text.startswith("{") else None
        return key if key is not None else Literal(text)

    return resolve


def _sanitize(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", text) or "tree"


def _suggest(name: str, candidates: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, sorted(set(candidates)), n=3, cutoff=0.6)
    if not close:
        return ""
    return " (did you mean " + " or ".join(f"'{c}'" for c in close) + "?)"


def _a(word: str) -> str:
    return ("an " if word[:1].lower() in "aeiou" else "a ") + word


def _model_port_name_problem(name: str) -> str | None:
    """Why BT.CPP's validatePortName refuses a TreeNodesModel port name, or None (it allows a
    leading underscore, which IsAllowedPortName does not)."""
    if name in RESERVED_ATTRIBUTES:
        return "is a reserved attribute name"
    if name[:1].isdigit():
        return "must not start with a digit"
    return name_problem(name)


def _bool_attr(text: str) -> bool | None:
    return _BOOL_TEXT.get(text.strip().lower())


def _validate_children_hook() -> Any:
    try:
        from bt_probe.bt import builtins as bt_nodes
    except ImportError:  # pragma: no cover - bt_nodes ships with bt_probe
        return None
    return getattr(bt_nodes, "validate_children", None)


class _BudgetError(Exception):
    """Checking the file has visited more than MAX_TOTAL_NODES nodes."""


class _Loader:
    def __init__(self, registry: Registry) -> None:
        self.registry = registry
        self.errors: list[tuple[int, int, int, TreeError]] = []
        self._seen: set[tuple[str, int, str]] = set()
        self.files: list[Path] = []
        self._file_index: dict[str, int] = {}
        self._real: dict[str, str] = {}  # realpath -> shown name, for files read
        self.trees: dict[str, _TreeDef] = {}
        self.models: list[_Model] = []  # every entry of every file's TreeNodesModel
        self.subtree_models: dict[str, _Model] = {}  # SubTree ID -> its (first) model
        self.used_as_subtree: set[str] = set()
        self.instances = 0
        self.anonymous = 0  # ID-less trees named so far (BehaviorTree_<n>)
        #: Blackboard entries of the tree being expanded: key -> the first port declared on it.
        self.entries: dict[str, _Entry] = {}
        self.main_entries: dict[str, type | None] = {}
        self.visited = 0
        self.reached: set[str] = set()
        self.tree_files: set[str] = set()  # files holding a <BehaviorTree>, even a broken one
        self._size_memo: dict[str, int] = {}
        self.validate_children = _validate_children_hook()

    # -- errors ---------------------------------------------------------------------------

    def error(self, file: str, line: int, message: str) -> None:
        err = TreeError(file, line, message)
        if err.key() in self._seen:
            return
        self._seen.add(err.key())
        order = self._file_index.get(file, len(self._file_index))
        self.errors.append((order, line, len(self.errors), err))

    def at(self, el: Element, message: str) -> None:
        self.error(el.file, el.line, message)

    def sorted_errors(self) -> list[TreeError]:
        return [e for *_, e in sorted(self.errors, key=lambda t: t[:3])]

    # -- phase 1: read files ----------------------------------------------------------------

    def read(self, path: Path, shown: str, stack: tuple[str, ...] = ()) -> Element | None:
        real = os.path.realpath(path)
        self._real[real] = shown
        self._file_index.setdefault(shown, len(self._file_index))
        try:
            root = parse_file(path, shown)
        except TreeError as e:
            self.error(e.file, e.line, e.message)
            return None
        self.files.append(path)
        stack = (*stack, real)
        if root.tag != "root":
            self.at(root, f'the root element must be <root BTCPP_format="4">, not <{root.tag}>')
            return root
        self._check_root_attrs(root)
        n_models = 0
        for child in root.children:
            if child.tag == "include":
                self._include(child, stack)
            elif child.tag == "BehaviorTree":
                self._tree(child, alone=len(root.children) == 1)
            elif child.tag == "TreeNodesModel":
                n_models += 1
                if n_models > 1:
                    self.at(child, "a file may hold only one <TreeNodesModel>")
                else:
                    self._model(child)
            else:
                self.at(
                    child,
                    f"unexpected <{child.tag}> in <root> "
                    "(expected <BehaviorTree>, <include> or <TreeNodesModel>)",
                )
        return root

    def _check_root_attrs(self, root: Element) -> None:
        fmt = root.get("BTCPP_format")
        if fmt is None:
            self.at(
                root,
                'missing BTCPP_format="4" on <root> '
                "(only BehaviorTree.CPP v4 files are supported; Groot2 saves v4)",
            )
        elif fmt.strip() != "4":
            self.at(root, f'BTCPP_format="{fmt}" is not supported (only format 4)')
        for name in root.attrs:
            if name in _ROOT_ATTRS or name in METADATA_ATTRS:
                continue
            if name == "xmlns" or name.startswith(("xmlns:", "xsi:")):
                continue
            self.at(root, f"unknown attribute '{name}' on <root>")

    def _include(self, el: Element, stack: tuple[str, ...]) -> None:
        for name in el.attrs:
            if name == "ros_pkg":
                self.at(el, "<include ros_pkg=...> is not supported (give a path)")
                return
            if name != "path" and name not in METADATA_ATTRS:
                self.at(el, f"unknown attribute '{name}' on <include>")
        rel = el.get("path")
        if not rel or not rel.strip():
            self.at(el, '<include> needs a path="..." attribute')
            return
        target = Path(rel.strip())
        if not target.is_absolute():
            target = Path(el.file).parent / target
        shown = os.path.normpath(str(target))
        real = os.path.realpath(target)
        if real in stack:
            chain = [self._real.get(r, r) for r in stack[stack.index(real) :]]
            self.at(el, "include cycle: " + " -> ".join([*chain, shown]))
            return
        if real in self._real:  # already read by another route
            return
        if not target.exists():
            self.at(el, f"included file '{rel}' not found ({shown})")
            return
        self.read(target, shown, stack)

    def _tree(self, el: Element, alone: bool = False) -> None:
        self.tree_files.add(el.file)
        tid = el.get("ID")
        for name in el.attrs:
            if name != "ID" and name not in METADATA_ATTRS:
                self.at(el, f"unknown attribute '{name}' on <BehaviorTree>")
        if tid is None and alone:
            # BT.CPP (xml_parsing.cpp, loadDocImpl) names an ID-less tree BehaviorTree_<n>,
            # counting such trees from 0 across the files read; it allows one only when it is
            # the only element in its <root> (VerifyXML).
            tid = f"BehaviorTree_{self.anonymous}"
            self.anonymous += 1
        elif tid is None:
            self.at(
                el,
                '<BehaviorTree> needs an ID="..." attribute: only a <BehaviorTree> that is the '
                "only element in <root> may leave it out",
            )
            return
        elif not self._check_id(el, "BehaviorTree", tid):
            return
        if self.registry.get(tid) is not None:
            self.at(
                el,
                f"BehaviorTree ID '{tid}' is the name of a registered node type; "
                "a tree ID must differ from every node type's name",
            )
            return
        if tid in self.trees:
            old = self.trees[tid].element
            self.at(el, f"BehaviorTree '{tid}' is defined twice (first at {old.file}:{old.line})")
            return
        tdef = _TreeDef(tid, el, self._file_index.get(el.file, 0))
        if len(el.children) != 1:
            self.at(
                el, f"BehaviorTree '{tid}' must have exactly one root node, has {len(el.children)}"
            )
            tdef.ok = False
        self.trees[tid] = tdef
        named: dict[str, Element] = {}
        for node in el.iter():
            if node.tag != "SubTree":
                continue
            if node.get("ID"):
                self.used_as_subtree.add(node.attrs["ID"])
            # BT.CPP (recursivelyCreateSubtree) refuses two SubTree instances with the same
            # path: the same name attribute in one tree.
            sub_name = node.get("name")
            if sub_name is None:
                continue
            if sub_name in named:
                self.at(
                    node,
                    f"Duplicate SubTree path '{sub_name}': another SubTree in BehaviorTree "
                    f"'{tid}' has this name (line {named[sub_name].line}); give each SubTree a "
                    "unique name, "
                    "or leave name out",
                )
            else:
                named[sub_name] = node

    def _check_id(self, el: Element, what: str, tid: str) -> bool:
        """Report (and return False) an ID BT.CPP's validateModelName refuses."""
        if not tid.strip():
            self.at(el, f"{what} ID is empty ({_ALLOWED_IDS})")
            return False
        if tid in RESERVED_IDS:
            self.at(el, f"{what} ID '{tid}' is reserved ({_ALLOWED_IDS})")
            return False
        problem = name_problem(tid)
        if problem:
            self.at(el, f"{what} ID {tid!r} {problem} ({_ALLOWED_IDS})")
            return False
        return True

    def _model(self, el: Element) -> None:
        ids: dict[str, Element] = {}
        for name in el.attrs:
            if name not in METADATA_ATTRS:
                self.at(el, f"unknown attribute '{name}' on <TreeNodesModel>")
        for entry in el.children:
            if entry.tag not in MODEL_TAGS:
                self.at(
                    entry,
                    f"unexpected <{entry.tag}> in <TreeNodesModel> "
                    "(expected Action, Condition, Control, Decorator or SubTree)",
                )
                continue
            mid = entry.get("ID")
            if not mid:
                self.at(entry, f"<{entry.tag}> in <TreeNodesModel> needs an ID attribute")
                continue
            for name in entry.attrs:
                if name != "ID" and name not in METADATA_ATTRS:
                    self.at(entry, f"unknown attribute '{name}' on TreeNodesModel entry '{mid}'")
            if mid in ids:
                old = ids[mid]
                self.at(entry, f"TreeNodesModel declares '{mid}' twice (first at line {old.line})")
                continue
            ids[mid] = entry
            model = _Model(entry.tag, mid, entry)
            for port_el in entry.children:
                if port_el.tag in ("description", "MetadataFields"):
                    continue
                if port_el.tag not in ("input_port", "output_port", "inout_port"):
                    self.at(port_el, f"unexpected <{port_el.tag}> in TreeNodesModel entry '{mid}'")
                    continue
                pname = port_el.get("name")
                if not pname:
                    self.at(port_el, f"<{port_el.tag}> of '{mid}' needs a name attribute")
                    continue
                problem = _model_port_name_problem(pname) if entry.tag == "SubTree" else None
                if problem:
                    self.at(
                        port_el,
                        f"SubTree '{mid}' port name {pname!r} {problem} ({ALLOWED_PORT_NAMES})",
                    )
                    continue
                for name in port_el.attrs:
                    if name not in ("name", "type", "default") and name not in METADATA_ATTRS:
                        self.at(port_el, f"unknown attribute '{name}' on <{port_el.tag}>")
                if pname in model.ports:
                    self.at(port_el, f"TreeNodesModel entry '{mid}' declares port '{pname}' twice")
                    continue
                model.ports[pname] = _ModelPort(
                    pname,
                    port_el.tag.removesuffix("_port"),
                    port_el.get("type"),
                    port_el.get("default"),
                    port_el.line,
                )
            self._add_model(model)

    def _add_model(self, model: _Model) -> None:
        """Keep every model entry (each file's is checked); one model per SubTree ID."""
        self.models.append(model)
        if model.tag != "SubTree":
            return
        old = self.subtree_models.get(model.id)
        if old is None:
            self.subtree_models[model.id] = model
            return

        def ports(m: _Model) -> dict[str, tuple[str, str | None]]:
            return {p.name: (p.direction, p.default) for p in m.ports.values()}

        if ports(old) != ports(model):
            self.at(
                model.element,
                f"TreeNodesModel: SubTree '{model.id}' is declared with other ports at "
                f"{old.element.file}:{old.element.line}",
            )

    # -- phase 2: check the TreeNodesModel against the registry -----------------------------

    def check_models(self) -> None:
        for model in self.models:
            el = model.element
            if model.tag == "SubTree":
                if model.id not in self.trees:
                    self.at(
                        el,
                        f"TreeNodesModel declares SubTree '{model.id}', but there is no "
                        f'<BehaviorTree ID="{model.id}">' + _suggest(model.id, self.trees),
                    )
                continue
            nt = self.registry.get(model.id)
            if nt is None:
                self.at(
                    el,
                    f"TreeNodesModel declares '{model.id}', which is not a registered node type"
                    + _suggest(model.id, self.registry.names()),
                )
                continue
            if nt.kind != model.tag:
                self.at(
                    el,
                    f"TreeNodesModel declares '{model.id}' as {_a(model.tag)}, "
                    f"but it is registered as {_a(nt.kind)}",
                )
            for mp in model.ports.values():
                self._check_model_port(model, nt, mp)

    def _check_model_port(self, model: _Model, nt: NodeType, mp: _ModelPort) -> None:
        file = model.element.file
        port = nt.port(mp.name)
        if port is None:
            known = ", ".join(p.name for p in nt.ports) or "none"
            self.error(
                file,
                mp.line,
                f"TreeNodesModel: {nt.name} has no port '{mp.name}' (its ports: {known})"
                + _suggest(mp.name, [p.name for p in nt.ports]),
            )
            return
        if port.direction != mp.direction:
            self.error(
                file,
                mp.line,
                f"TreeNodesModel: {nt.name} port '{mp.name}' is {_a(mp.direction)} port here, "
                f"but {_a(port.direction)} port in the registry",
            )
        if mp.type:
            mt = _model_type(mp.type)
            if mt is not None and port.typed and port.type in TYPE_NAMES and mt is not port.type:
                self.error(
                    file,
                    mp.line,
                    f"TreeNodesModel: {nt.name} port '{mp.name}' has type '{mp.type}' here, "
                    f"but '{type_name(port.type)}' in the registry",
                )
        if mp.default is not None:
            if port.default is REQUIRED:
                self.error(
                    file,
                    mp.line,
                    f"TreeNodesModel: {nt.name} port '{mp.name}' has default '{mp.default}' "
                    "here, but is required (has no default) in the registry",
                )
                return
            try:
                same = port.parse_literal(mp.default) == port.parse_literal(port.default)
            except PortError:
                same = mp.default == _default_text(port.default)
            if not same:
                self.error(
                    file,
                    mp.line,
                    f"TreeNodesModel: {nt.name} port '{mp.name}' has default '{mp.default}' "
                    f"here, but '{_default_text(port.default)}' in the registry",
                )

    # -- phase 3: the main tree -----------------------------------------------------------

    def choose_main(self, root: Element, main: str | None) -> str | None:
        if main is not None:
            if main not in self.trees:
                self.at(
                    root,
                    f"no BehaviorTree '{main}' to run (trees: {', '.join(self.trees) or 'none'})"
                    + _suggest(main, self.trees),
                )
                return None
            return main
        named = root.get("main_tree_to_execute")
        if named is not None:
            if named not in self.trees:
                self.at(
                    root,
                    f'main_tree_to_execute="{named}" names no BehaviorTree '
                    f"(trees: {', '.join(self.trees) or 'none'})" + _suggest(named, self.trees),
                )
                return None
            return named
        own = [t for t in self.trees.values() if t.element.file == root.file]
        candidates = own or list(self.trees.values())
        if not candidates:
            if not self.tree_files:
                self.at(root, "the file defines no <BehaviorTree>")
            return None
        if len(candidates) == 1:
            return candidates[0].id
        top = [t for t in candidates if t.id not in self.used_as_subtree]
        if len(top) == 1:
            return top[0].id
        names = ", ".join(t.id for t in (top or candidates))
        self.at(
            root,
            f"no main tree among several ({names}): set main_tree_to_execute on <root>",
        )
        return None

    # -- phase 4: sizes ---------------------------------------------------

    def size(self, tid: str, stack: tuple[str, ...] = ()) -> int:
        if tid in self._size_memo:
            return self._size_memo[tid]
        tdef = self.trees.get(tid)
        if tdef is None or tdef.body is None or tid in stack:
            return 0
        total = 0
        for el in tdef.body.iter():
            total += 1
            sid = el.get("ID") if el.tag == "SubTree" else None
            if sid is not None and sid in self.trees:
                total += self.size(sid, (*stack, tid))
        self._size_memo[tid] = total
        return total

    def check_sizes(self) -> set[str]:
        """Report trees that expand beyond MAX_NODES; return the IDs of all trees too large."""
        big = {tid for tid in self.trees if self.size(tid) > MAX_NODES}
        for tid in big:
            body = self.trees[tid].body
            subs = {el.get("ID") for el in body.iter() if el.tag == "SubTree"} if body else set()
            if not (subs & big):
                el = self.trees[tid].element
                self.at(
                    el,
                    f"BehaviorTree '{tid}' expands to {self.size(tid)} nodes through its "
                    f"SubTrees, more than the limit of {MAX_NODES}",
                )
        return big

    # -- phase 5: expand and build ------------------------------------------------------------

    def expand_root(self, tid: str) -> py_trees.behaviour.Behaviour | None:
        body = self.trees[tid].body
        if body is None:
            return None
        scope = _Scope(None, {}, False, "", (tid,))
        self.entries = {}  # each tree checked has its own blackboard, as a BT.CPP tree has
        return self.node(body, scope)

    def node(self, el: Element, scope: _Scope) -> py_trees.behaviour.Behaviour | None:
        self.visited += 1
        if self.visited > MAX_TOTAL_NODES:
            raise _BudgetError
        if el.tag == "SubTree":
            return self.subtree(el, scope)
        explicit = el.tag in EXPLICIT_TAGS
        type_name_ = el.get("ID") if explicit else el.tag
        if explicit and not type_name_:
            self.at(el, f"<{el.tag}> needs an ID attribute naming the node type")
            self._check_children_only(el, scope)
            return None
        assert type_name_ is not None
        nt = self.registry.get(type_name_)
        if nt is None:
            self._unknown(el, type_name_)
            self._check_children_only(el, scope)
            return None
        if explicit and nt.kind != el.tag:
            self.at(el, f'<{el.tag} ID="{type_name_}">: {type_name_} is {_a(nt.kind)}')

        failed = False
        written: dict[str, str] = {}
        conditions: dict[str, str] = {}
        for name, value in el.attrs.items():
            if name == "name" or (explicit and name == "ID"):
                continue
            if nt.port(name) is not None:
                written[name] = value
                continue
            if name in SCRIPT_ATTRS:
                conditions[name] = value
            elif name in METADATA_ATTRS:
                continue
            elif name == "_autoremap":
                self.at(el, "_autoremap is only valid on <SubTree>")
                failed = True
            else:
                known = ", ".join(p.name for p in nt.ports) or "none"
                self.at(
                    el,
                    f"{type_name_}: undeclared port '{name}' (ports: {known})"
                    + _suggest(name, [p.name for p in nt.ports]),
                )
                failed = True

        resolved: dict[str, str] = {}
        parsed: dict[str, Any] = {}
        # What each port is given: as written, else a default BT.CPP reads as a blackboard
        # reference (`{key}`, or `{=}`: the port's own name), scoped like a written `{key}`.
        given = dict(written)
        for declared in nt.ports:
            ref = declared.default_reference() if declared.name not in given else None
            if ref is not None:
                given[declared.name] = "{" + ref + "}"
        for name, value in given.items():
            port = nt.port(name)
            assert port is not None
            if (nt.name, name) in KEY_NAME_PORTS:
                value_r = self._resolve_key_name(el, scope, type_name_, name, value)
            else:
                if value.strip() == SAME_NAME:  # BT.CPP getRemappedKey: the port's own name
                    value = "{" + name + "}"
                value_r = self._resolve(el, scope, value, f"{type_name_}: ")
            if value_r is None:
                failed = True
                continue
            resolved[name] = value_r.text
            ok, parsed_value = self._check_value(el, nt, port, value_r)
            if ok:
                parsed[name] = parsed_value
                failed |= not self._declare_entry(el, nt, port, value_r.text)
            else:
                failed = True
        for port in nt.ports:
            if port.required and port.name not in written:
                self.at(el, f"{type_name_}: missing required port '{port.name}'")
                failed = True
        for name in SCRIPT_PORTS.get(nt.name, ()):
            code = parsed.get(name)
            if isinstance(code, str) and blackboard_reference(code) is None:
                failed |= self._parse_script(el, f"{type_name_} port '{name}'", code) is None
        bound = self._bind_conditions(el, scope, conditions)
        failed |= bound is None

        children = [self.node(c, scope) for c in el.children]
        n = len(el.children)
        count_problem = self._count_problem(nt, n)
        if count_problem:
            self.at(el, count_problem)
            failed = True
        elif (check := self._children_check(nt)) is not None:
            try:
                problem = check(nt.name, dict(parsed), n)
            except Exception as e:  # a bug in the hook must not hide the tree's other errors
                problem = f"cannot check children: {type(e).__name__}: {e}"
            if problem:
                self.at(el, f"{type_name_}: {problem}" if type_name_ not in problem else problem)
                failed = True
        if failed or any(c is None for c in children):
            return None

        name = el.get("name") or type_name_
        try:
            behaviour = nt.factory(name, parsed, list(children))  # type: ignore[arg-type]
        except Exception as e:
            self.at(el, f"{type_name_}: cannot build: {e}")
            return None
        behaviour.bt_meta = NodeMeta(  # type: ignore[attr-defined]
            type=type_name_,
            kind=nt.kind,
            ports=resolved,
            subtree=scope.path[1:],
            file=el.file,
            line=el.line,
        )
        behaviour.bt_local_ports = dict(written)  # type: ignore[attr-defined]
        self._lock_entries(behaviour)
        bind_scripts = getattr(behaviour, "bind_scripts", None)
        if callable(bind_scripts):  # Script, ScriptCondition, Precondition
            env = BlackboardEnvironment(_script_keys(scope), declared=self.entries)
            bind_scripts(env, self.registry.enums)
        bind_enums = getattr(behaviour, "bind_enums", None)
        if callable(bind_enums):  # SwitchN: cases may name enums
            bind_enums(self.registry.enums)
        bind_declared = getattr(behaviour, "bind_declared_entries", None)
        if callable(bind_declared):  # SetBlackboard: parses text for a declared entry's type
            bind_declared(self.entries)
        assert bound is not None
        install_conditions(behaviour, bound)
        return behaviour

    def _declare_entry(self, el: Element, nt: NodeType, port: Port, text: str) -> bool:
        """Declare the entry a `{key}` port value names, as BT.CPP's createNodeFromXML does;
        report (and return False) a typed port on an entry another typed port declared with
        an incompatible type.

        BT.CPP's rule: the first port on an entry gives it its type (none for an untyped port);
        a later port conflicts when both are typed, the types differ, and the entry's type is
        not std::string (a string entry converts to any type when read).
        """
        key = blackboard_reference(text)
        if key is None:
            return True
        kind: type | None = port.type
        if (nt.name, port.name) in UNTYPED_PORTS or port.type is AnyTypeAllowed:
            kind = None
        here = _Entry(kind, nt.name, port.name, el.file, el.line, _shown_key(el, port.name))
        first = self.entries.setdefault(key, here)
        if first is here or first.type is kind or kind in _OPEN or first.type in _OPEN:
            return True
        if first.type is str:
            return True
        self.at(
            el,
            f"{nt.name} port '{port.name}' ({type_name(kind)}) uses entry {here.shown}, which "
            f"{first.node} port '{first.port}' at {first.file}:{first.line} declared "
            f"{type_name(first.type)}: ports on one entry must have the same type (or be "
            "untyped, or the entry a std::string)",
        )
        return False

    def _lock_entries(self, behaviour: py_trees.behaviour.Behaviour) -> None:
        """Give each `{key}` binding of a ported behaviour its entry's declared type, which
        `PortedBehaviour.set_port` keeps at run time."""
        bindings = getattr(getattr(behaviour, "ports", None), "bindings", None)
        if not isinstance(bindings, dict):
            return
        for binding in bindings.values():
            key = getattr(binding, "key", None)
            entry = self.entries.get(key) if isinstance(key, str) else None
            if entry is not None and hasattr(binding, "entry_type"):
                binding.entry_type = entry.type

    def _parse_script(self, el: Element, what: str, text: str) -> Script | None:
        """`text` parsed, or None with the error reported as file:line: what: column N: ..."""
        try:
            return parse_script(text, self.registry.enums)
        except ScriptError as e:
            self.at(el, f"{what}: column {e.column}: {e.message}")
            return None

    def _bind_conditions(
        self, el: Element, scope: _Scope, conditions: dict[str, str]
    ) -> dict[str, BoundScript] | None:
        """The element's pre/post-condition scripts parsed and bound to `scope`'s keys; None
        when one does not parse (each error reported)."""
        bound: dict[str, BoundScript] = {}
        ok = True
        # `declared` is the tree's live entry table: complete once the tree is built
        env = (
            BlackboardEnvironment(_script_keys(scope), declared=self.entries)
            if conditions
            else None
        )
        for name, text in conditions.items():
            script = self._parse_script(el, name, text)
            if script is None:
                ok = False
            elif env is not None:
                bound[name] = BoundScript(script, env, f"{el.file}:{el.line}: <{el.tag}> {name}")
        return bound if ok else None

    def _children_check(self, nt: NodeType) -> Callable[[str, Any, int], Any] | None:
        """The built-ins' `validate_children(name, ports, n)` for a built-in node, else None.

        A BuiltinNodeType's own `check(ports, n)` is the same test without the lookup
        (validate_children rebuilds the built-in list on every call), so use it when present;
        the child count it also checks is already checked here.
        """
        own = getattr(nt, "check", None)
        if callable(own):
            return lambda _name, ports, n: own(ports, n)
        if nt.origin == "builtin" and not hasattr(nt, "check"):
            return self.validate_children
        return None

    def _unknown(self, el: Element, name: str) -> None:
        if name in self.trees:
            self.at(el, f'<{name}> names a BehaviorTree: write <SubTree ID="{name}"/>')
        elif name == "SubTreePlus":
            self.at(el, '<SubTreePlus> is not supported: use <SubTree> with _autoremap="true"')
        elif name in BTCPP_BUILTINS:
            self.at(el, f"<{name}> (a BehaviorTree.CPP built-in) is not supported by bt_probe")
        elif name in ("root", "BehaviorTree", "include", "TreeNodesModel"):
            self.at(el, f"<{name}> cannot appear inside a tree")
        else:
            self.at(
                el,
                f"unknown node type '{name}'" + _suggest(name, [*self.registry.names(), "SubTree"]),
            )

    def _check_children_only(self, el: Element, scope: _Scope) -> None:
        for child in el.children:
            self.node(child, scope)

    @staticmethod
    def _count_problem(nt: NodeType, n: int) -> str | None:
        lo, hi = nt.min_children, nt.max_children
        if hi == 0 and n > 0:
            return f"{nt.name} is a leaf ({nt.kind}) and takes no children, but has {n}"
        if lo == hi == 1 and n != 1:
            return f"{nt.kind.lower()} {nt.name} needs exactly 1 child, has {n}"
        if n < lo:
            kind = nt.kind.lower()
            return f"{kind} {nt.name} needs at least {lo} child{'ren' if lo > 1 else ''}, has {n}"
        if hi is not None and n > hi:
            return f"{nt.kind.lower()} {nt.name} takes at most {hi} children, has {n}"
        return None

    def _resolve(self, el: Element, scope: _Scope, text: str, what: str) -> _Value | None:
        root = root_reference(text)
        if root is not None:  # `{@key}`: the main tree's entry, past every SubTree scope
            return _Value("{" + root + "}")
        try:
            key = blackboard_reference(text)
        except PortError as e:
            self.at(el, f"{what}{e}")
            return None
        if key is None:
            return _Value(text)
        return scope.resolve(key)

    def _resolve_key_name(
        self, el: Element, scope: _Scope, type_name_: str, port: str, text: str
    ) -> _Value | None:
        """A port holding a bare entry name (or `{name}`): rename it as SubTree scoping says."""
        bare = text.strip()
        braced = bare.startswith("{") and bare.endswith("}")
        key = bare[1:-1].strip() if braced else bare
        if not _IDENT.match(key):
            return _Value(text)  # not a plain name: the node's own check decides
        value = scope.resolve(key)
        ref = blackboard_reference(value.text)
        if ref is None:
            self.at(
                el,
                f"{type_name_}: port '{port}' names entry '{key}', which the enclosing "
                f"SubTree sets to the literal {value.text!r}; remap it to a {{key}} instead",
            )
            return None
        return _Value("{" + ref + "}" if braced else ref)

    def _check_value(
        self, el: Element, nt: NodeType, port: Port, value: _Value
    ) -> tuple[bool, Any]:
        key: str | None
        problem: str | None
        try:
            key = blackboard_reference(value.text)
        except PortError as e:  # a literal from a SubTree that looks like a broken reference
            key, problem = None, str(e)
        else:
            if key is not None:
                return True, value.text
            problem = None
        if problem is None and port.direction != "input":
            problem = (
                f"{port.direction} port '{port.name}' needs a blackboard key "
                f"'{{key}}', got literal {value.text!r}"
            )
        if problem is None:
            try:
                return True, port.parse_literal(value.text)
            except PortError as e:
                problem = str(e)
        if value.origin is not None:
            file, line = value.origin
            self.error(
                file, line, f"{value.what} reaches {nt.name} at {el.file}:{el.line}: {problem}"
            )
        else:
            self.at(el, f"{nt.name}: {problem}")
        return False, None

    def subtree(self, el: Element, scope: _Scope) -> py_trees.behaviour.Behaviour | None:
        sid = el.get("ID")
        failed = False
        if el.children:
            self.at(el, f"<SubTree> takes no children, has {len(el.children)}")
            failed = True
        if not sid:
            self.at(el, '<SubTree> needs an ID="..." attribute naming a BehaviorTree')
            return None
        autoremap = False
        local: dict[str, str] = {}
        conditions: dict[str, str] = {}
        for name, value in el.attrs.items():
            if name in ("ID", "name"):
                continue
            if name == "_autoremap":
                flag = _bool_attr(value)
                if flag is None:
                    self.at(el, f"_autoremap must be true or false, got {value!r}")
                    failed = True
                else:
                    autoremap = flag
            elif name in SCRIPT_ATTRS:
                conditions[name] = value
            elif name == "__shared_blackboard":
                self.at(
                    el, '__shared_blackboard (BT.CPP v3) is not supported: use _autoremap="true"'
                )
                failed = True
            elif name in METADATA_ATTRS:
                continue
            elif name.startswith("_"):
                self.at(el, f"unknown attribute '{name}' on <SubTree> (ports cannot start with _)")
                failed = True
            else:
                local[name] = value
        if self.registry.get(sid) is not None and sid not in self.trees:
            self.at(
                el,
                f"SubTree ID '{sid}' is the name of a registered node type: "
                f"write <{sid}/> for the node, or give the tree another ID",
            )
            return None
        if sid not in self.trees:
            if self._check_id(el, "SubTree", sid):
                self.at(el, f"unknown SubTree ID '{sid}'" + _suggest(sid, self.trees))
            return None
        if sid in scope.path:
            cycle = " -> ".join([*scope.path[scope.path.index(sid) :], sid])
            self.at(el, f"SubTree recursion: {cycle}")
            return None

        model = self.subtree_models.get(sid)
        if model is not None and model.tag == "SubTree":
            for mp in model.ports.values():
                if mp.name in local or autoremap:
                    continue
                if mp.default is None:
                    self.at(
                        el,
                        f"SubTree '{sid}' needs port '{mp.name}' (declared without a default in "
                        f"the TreeNodesModel at {model.element.file}:{mp.line})",
                    )
                    failed = True
                else:
                    local[mp.name] = mp.default
        # A remapped port that nothing inside uses is allowed, as in BT.CPP.
        remap: dict[str, _Value] = {}
        for name, value in local.items():
            text = "{" + name + "}" if value.strip() == "{=}" else value
            where = f"SubTree '{sid}' port '{name}'"
            v = self._resolve(el, scope, text, f"{where}: ")
            if v is None:
                failed = True
                continue
            if v.origin is None and blackboard_reference(v.text) is None:
                v = _Value(v.text, (el.file, el.line), f'{where}="{v.text}"')
            remap[name] = v
        bound = self._bind_conditions(el, scope, conditions)  # the parent's keys, as BT.CPP
        if failed or bound is None:
            self._expand_for_errors(sid, scope, remap, autoremap)
            return None

        self.instances += 1
        self.reached.add(sid)
        prefix = f"_s{self.instances}_{_sanitize(sid)}__"
        child_scope = _Scope(scope, remap, autoremap, prefix, (*scope.path, sid))
        body = self.trees[sid].body
        if body is None:
            return None
        child = self.node(body, child_scope)
        if child is None:
            return None
        node = SubTreeNode(el.get("name") or sid, child, sid, autoremap, prefix)
        node.bt_meta = NodeMeta(  # type: ignore[attr-defined]
            type="SubTree",
            kind="SubTree",
            ports={k: v.text for k, v in remap.items()},
            subtree=child_scope.path[1:],
            file=el.file,
            line=el.line,
        )
        node.bt_local_ports = dict(local)  # type: ignore[attr-defined]
        install_conditions(node, bound)
        return node

    def _expand_for_errors(
        self, sid: str, scope: _Scope, remap: dict[str, _Value], autoremap: bool
    ) -> None:
        """Check a SubTree's body even when its <SubTree> element is broken."""
        body = self.trees[sid].body
        if body is not None:
            self.reached.add(sid)
            self.instances += 1
            prefix = f"_s{self.instances}_{_sanitize(sid)}__"
            self.node(body, _Scope(scope, remap, autoremap, prefix, (*scope.path, sid)))


def _load(
    path_or_name: str | os.PathLike[str], registry: Registry | None, main: str | None
) -> tuple[_Loader, py_trees.behaviour.Behaviour | None, str | None]:
    from bt_probe.files.resources import resolve

    if registry is None:
        from bt_probe.bt.plugins import default_registry

        registry = default_registry()
    loader = _Loader(registry)
    try:
        path = resolve("trees", path_or_name)
    except BtProbeError as e:
        loader.error(str(path_or_name), 1, getattr(e, "message", str(e)))
        return loader, None, None
    shown = str(path_or_name) if Path(path_or_name) == path else str(path)
    root_el = loader.read(path, shown)
    if root_el is None or root_el.tag != "root":
        return loader, None, None
    loader.check_models()
    main_id = loader.choose_main(root_el, main)
    big = loader.check_sizes()
    root = None
    try:
        if main_id is not None and main_id not in big:
            root = loader.expand_root(main_id)
            loader.main_entries = {k: e.type for k, e in loader.entries.items()}
        # Check (and discard) the trees the main tree does not use: first those no SubTree
        # uses (their expansion covers the trees they use), then any left (cycles).
        for pass_ in (0, 1):
            for tid in loader.trees:
                done = tid in loader.reached or tid == main_id or tid in big
                if done or (pass_ == 0 and tid in loader.used_as_subtree):
                    continue
                loader.reached.add(tid)
                loader.expand_root(tid)
    except _BudgetError:
        root = None
        loader.at(
            root_el,
            f"checking this file's trees visits more than {MAX_TOTAL_NODES} nodes "
            "(too many or too large trees)",
        )
    return loader, root, main_id


def load_tree(
    path_or_name: str | os.PathLike[str],
    registry: Registry | None = None,
    main: str | None = None,
) -> LoadedTree:
    """Load and check a tree file (a path, or a shipped tree's name); raise its first error.

    `registry` defaults to `default_registry()`; `main` overrides `main_tree_to_execute`.
    """
    loader, root, main_id = _load(path_or_name, registry, main)
    errors = loader.sorted_errors()
    if errors:
        first = errors[0]
        first.others = errors[1:]  # type: ignore[attr-defined]
        raise first
    assert root is not None and main_id is not None
    root.bt_tree_id = main_id  # type: ignore[attr-defined]
    return LoadedTree(
        root=root,
        main_id=main_id,
        files=list(loader.files),
        trees={tid: t.element for tid, t in loader.trees.items()},
        entries=dict(loader.main_entries),
    )


def validate(
    paths: Sequence[str | os.PathLike[str]] | str | os.PathLike[str],
    registry: Registry | None = None,
) -> list[TreeError]:
    """Every problem of every file (and the files they include), one TreeError each."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out: list[TreeError] = []
    seen: set[tuple[str, int, str]] = set()
    for p in paths:
        loader, _root, _main = _load(p, registry, None)
        for err in loader.sorted_errors():
            if err.key() not in seen:
                seen.add(err.key())
                out.append(err)
    return out
