"""Parser for SCONE's ZML text format (``.scone``, ``.zml``, ``.hfd``).

The grammar is ``grammar/scone.lark``; this module walks its parse tree in document order and builds a
:class:`~scone_py.dsl.propnode.PropNode` tree, resolving what SCONE resolves while it reads:

* ``<< file >>`` includes (relative to the including file; the included file's top-level children are appended at
  the include point; nested includes; cycles are an error),
* macros ``$x = ...`` scoped to the enclosing ``{ }`` (whole-node ``$x`` copies value and children; ``${x}`` inside
  a token is replaced by the macro's value), and
* ``@a.b.c`` references to earlier content of the same file.

After loading, the legacy ``INCLUDE { file = ... merge_children = 0/1 }`` nodes are replaced, as SCONE's
``load_file_with_include`` does. Every key and value keeps its file, line and column.
"""
from __future__ import annotations

import functools
import os
from pathlib import Path

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from scone_py.core import resources
from scone_py.core.errors import Location, SconeError, register_source
from scone_py.core.parfile import read_text_file, write_atomic
from scone_py.dsl.propnode import PropNode

#: Include depth limit (SCONE's legacy INCLUDE stops at 100 levels).
MAX_INCLUDE_DEPTH = 100

_TOKEN_NAMES = {
    "LBRACE": "'{'", "RBRACE": "'}'", "LBRACK": "'['", "RBRACK": "']'", "INCLUDE_OPEN": "'<<'",
    "INCLUDE_CLOSE": "'>>'", "TOKEN": "a value", "$END": "the end of the file", "_SEP": "'='",
    "EQUAL": "'='", "__ANON_0": "': '",
}


@functools.lru_cache(maxsize=1)
def grammar() -> Lark:
    """The compiled lark parser (LALR, one instance per process): loaded from the cache folder beside numba's
    kernels when a parser of this grammar and lark version was saved there (2 ms), else built (about 35 ms) and
    saved."""
    text = (resources.data_path("grammar") / "scone.lark").read_text(encoding="utf-8")
    cached = _parser_cache_file(text)
    if cached is not None:
        try:
            with open(cached, "rb") as f:
                return Lark.load(f)
        except Exception:  # absent, unreadable or from another lark: built again below
            pass
    parser = Lark(text, parser="lalr", lexer="contextual", maybe_placeholders=False)
    if cached is not None:
        _save_parser(parser, cached)
    return parser


def _parser_cache_file(text: str) -> Path | None:
    """Where the built parser of this grammar text is kept (None without a cache folder)."""
    import hashlib

    import lark

    folder = os.environ.get("NUMBA_CACHE_DIR")
    if not folder:
        return None
    key = hashlib.sha1(f"{lark.__version__}\n{text}".encode()).hexdigest()[:16]
    return Path(folder) / f"grammar-{key}.lark"


def _save_parser(parser: Lark, path: Path) -> None:
    """Save the parser atomically (readers see the whole file or none); a folder that cannot be written is no
    error."""
    import io

    buffer = io.BytesIO()
    try:
        parser.save(buffer)
        write_atomic(path, buffer.getvalue())
    except (OSError, SconeError):
        pass


# ----------------------------------------------------------------------------------------------------------------
# token decoding


def _decode_escape(s: str, i: int) -> tuple[str, int]:
    """Decode the escape at ``s[i] == '\\'`` as SCONE does; return (char, characters consumed)."""
    if i + 1 >= len(s):
        return "\\", 1
    c = s[i + 1]
    simple = {"\\": "\\", '"': '"', "r": "\r", "n": "\n", "t": "\t"}
    if c in simple:
        return simple[c], 2
    # up to three octal digits; only values 1..31 give a character, anything else gives '?'
    value, n = 0, 1
    while n <= 3 and i + n < len(s) and "0" <= s[i + n] < "8":
        value = value * 8 + int(s[i + n])
        n += 1
    if n > 1 and 0 < value < 32:
        return chr(value), n
    return "?", n


def decode_token(raw: str) -> str:
    """The string value of a raw token.

    Quoted sections are decoded (escapes ``\\\\ \\" \\r \\n \\t`` and octal ``\\NNN``). As in SCONE's tokenizer, the
    unquoted text *before* a quoted section is dropped and the text after it is kept: ``abc"d e"f`` reads as
    ``d ef`` (xo ``char_stream::get_token``).
    """
    if '"' not in raw and "'" not in raw:
        return raw
    out: list[str] = []
    i, start = 0, 0
    while i < len(raw):
        c = raw[i]
        if c in "\"'":
            # the unquoted text raw[start:i] before a quote is dropped (see docstring)
            quote, i = c, i + 1
            while i < len(raw) and raw[i] != quote:
                if raw[i] == "\\":
                    ch, n = _decode_escape(raw, i)
                    out.append(ch)
                    i += n
                else:
                    out.append(raw[i])
                    i += 1
            i += 1  # closing quote
            start = i
        else:
            i += 1
    out.append(raw[start:])
    return "".join(out)


# ----------------------------------------------------------------------------------------------------------------
# parsing


def _friendly_syntax_error(err: UnexpectedInput, text: str, file: str | None) -> SconeError:
    line, col = getattr(err, "line", 1) or 1, getattr(err, "column", 1) or 1
    loc = Location(file, line, col)
    if isinstance(err, UnexpectedCharacters):
        pos = err.pos_in_stream or 0
        ch = text[pos] if pos < len(text) else ""
        if ch in "\"'":
            hint = ("add the closing \", or write a quote inside the string as \\\"" if ch == '"'
                    else "add the closing ', or put text containing ' between double quotes")
            return SconeError(f"unterminated quoted string (no closing {ch})", loc, hint)
        if text.startswith("/*", pos):
            return SconeError("unterminated comment: '/*' has no matching '*/'", loc, "close the comment with */")
        if text.startswith("*/", pos):
            return SconeError("'*/' without an opening '/*'", loc, "remove it, or open the comment with /*")
        return SconeError(f"unexpected character {ch!r}", loc)
    if isinstance(err, (UnexpectedToken, UnexpectedEOF)):
        tok = getattr(err, "token", None)
        expected = set(getattr(err, "expected", set()) or set())
        if tok is None or tok.type == "$END":
            opener = _unclosed_opener(text)
            if opener is not None:
                oline, ocol, ch = opener
                return SconeError(f"unexpected end of file: '{ch}' opened here is never closed",
                                  Location(file, oline, ocol),
                                  f"add the matching '{'}' if ch == '{' else ']'}'")
            return SconeError("unexpected end of file", loc)
        loc = Location(file, tok.line, tok.column, max(1, len(str(tok))))
        if tok.type == "RBRACE" and "RBRACE" not in expected:
            return SconeError("unexpected '}': no block is open here", loc,
                              "remove it, or check the braces above it")
        if tok.type == "RBRACK" and "RBRACK" not in expected:
            return SconeError("unexpected ']': no array is open here", loc, "remove it, or check the brackets above")
        if tok.type == "INCLUDE_CLOSE":
            return SconeError("'>>' without an opening '<<'", loc)
        if expected & {"_SEP", "EQUAL", "__ANON_0", "LBRACE", "LBRACK"} and tok.type not in ("RBRACE", "RBRACK"):
            prev = _previous_token(text, tok)
            what = f"after '{prev}'" if prev else "after the key"
            return SconeError(f"expected '=', ':', '{{' or '[' {what}, found {str(tok)!r}", loc,
                              "write key = value (a value with spaces must be quoted)")
        if "INCLUDE_CLOSE" in expected:
            return SconeError("'<<' has no matching '>>'", loc, "write << path/to/file.scone >>")
        if tok.type in ("_SEP", "EQUAL", "__ANON_0") or str(tok) in ("=", ": "):
            return SconeError(f"unexpected {str(tok).strip()!r}: a key must come before it", loc)
        names = ", ".join(sorted(_TOKEN_NAMES.get(e, e) for e in expected)) or "something else"
        return SconeError(f"unexpected {str(tok)!r} (expected {names})", loc)
    return SconeError(str(err), loc)


def _lex(text: str):
    return grammar().lex(text, dont_ignore=False)


def _previous_token(text: str, tok: Token) -> str | None:
    prev = None
    try:
        for t in _lex(text):
            if t.start_pos >= tok.start_pos:
                break
            prev = str(t)
    except UnexpectedInput:
        return None
    return prev


def _unclosed_opener(text: str):
    stack = []
    try:
        for t in _lex(text):
            if t.type in ("LBRACE", "LBRACK"):
                stack.append((t.line, t.column, str(t)))
            elif t.type in ("RBRACE", "RBRACK") and stack:
                stack.pop()
    except UnexpectedInput:
        return None
    return stack[-1] if stack else None


class _FileReader:
    """Builds the tree of one file (its own macros and its own root for @ references)."""

    def __init__(self, file: Path | None, include_stack: tuple[Path, ...], included: list[Path]):
        self.file = file
        self.fname = str(file) if file is not None else None
        self.folder = file.parent if file is not None else Path.cwd()
        self.include_stack = include_stack
        self.included = included
        self.root = PropNode()
        self.macros: list[PropNode] = []

    def loc(self, tok: Token) -> Location:
        return Location(self.fname, tok.line or 1, tok.column or 1, max(1, len(str(tok))))

    # -- layers ---------------------------------------------------------------------------------------------------
    def read(self, tree: Tree) -> PropNode:
        self.layer(tree.children, self.root)
        return self.root

    def layer(self, items, parent: PropNode) -> None:
        n_macros = len(self.macros)
        for item in items:
            if isinstance(item, Token):  # braces of a group
                continue
            kind = item.data
            if kind == "include":
                self.include(item, parent)
            elif kind in ("pair", "labelled_group", "labelled_array"):
                label_tok, value = item.children[0], item.children[-1]
                target = self.label(label_tok, parent)
                self.assign(target, value)
            elif kind in ("attached_group", "attached_array"):
                block = item.children[0]
                if not parent.children:
                    opener = block.children[0]
                    raise SconeError(f"'{opener}' has no item before it to attach to", self.loc(opener),
                                     "write key { ... } or key = value { ... }")
                target = parent.children[-1]
                if kind == "attached_group":
                    self.layer(block.children, target)
                else:
                    self.array(block.children, target)
        del self.macros[n_macros:]

    def array(self, items, parent: PropNode) -> None:
        for item in items:
            if isinstance(item, Token):
                continue
            if item.data == "include":
                self.include(item, parent)
            else:
                child = parent.add(PropNode("", key_loc=self._first_loc(item)))
                self.assign(child, item)

    def _first_loc(self, tree: Tree) -> Location | None:
        for tok in tree.scan_values(lambda v: isinstance(v, Token)):
            return self.loc(tok)
        return None

    def label(self, tok: Token, parent: PropNode) -> PropNode:
        key = decode_token(str(tok))
        loc = self.loc(tok)
        if not key or not key[0].isprintable() or key[0].isspace():
            raise SconeError(f"invalid key {key!r}", loc, "a key must start with a visible character")
        node = PropNode(key, key_loc=loc)
        if key.startswith("$"):
            self.macros.append(node)
        else:
            parent.add(node)
        return node

    # -- values ---------------------------------------------------------------------------------------------------
    def assign(self, target: PropNode, value: Tree) -> None:
        if value.data == "group":
            self.layer(value.children, target)
        elif value.data == "array":
            self.array(value.children, target)
        else:
            self.scalar(target, value.children[0])  # type: ignore[arg-type]  # a scalar's child is its token

    def scalar(self, target: PropNode, tok: Token) -> None:
        text = decode_token(str(tok))
        loc = self.loc(tok)
        if text.startswith("@"):
            ref = self.root.query(text[1:])
            if ref is None:
                raise SconeError(f"could not find {text}: no earlier key {text[1:]!r} in this file", loc,
                                 "an @ reference copies an earlier node of the same file, by its dotted path")
            self._copy_into(target, ref, f"copied from @{text[1:]}")
            target.value_loc = loc
            return
        if len(text) >= 2 and text[0] == "$" and text[1] != "{":
            macro = self._macro(text)
            if macro is None:
                raise SconeError(f"undefined variable {text}", loc, self._macro_hint())
            self._copy_into(target, macro, f"value of macro {text} defined at {macro.key_loc}")
            target.value_loc = loc
            return
        # inline macros ${name}
        p = text.find("${")
        while p != -1:
            pe = text.find("}", p)
            if pe == -1:
                raise SconeError(f"'${{' without matching '}}' in {text!r}", loc)
            macro = self._macro("$" + text[p + 2:pe])
            if macro is None:
                raise SconeError(f"undefined variable {text[p:pe + 1]}", loc, self._macro_hint())
            text = text[:p] + macro.value + text[pe + 1:]
            p = text.find("${", p + len(macro.value))
        target.value = text
        target.value_loc = loc

    def _macro(self, name: str) -> PropNode | None:
        for m in reversed(self.macros):
            if m.key == name:
                return m
        return None

    def _macro_hint(self) -> str:
        names = sorted({m.key for m in self.macros})
        if names:
            return "macros visible here: " + ", ".join(names)
        return "define it first with $name = value, in this block or one around it (macros do not cross files)"

    @staticmethod
    def _copy_into(target: PropNode, source: PropNode, origin: str) -> None:
        target.value = source.value
        target.children.extend(c.copy() for c in source.children)
        target.origin = origin

    # -- includes -------------------------------------------------------------------------------------------------
    def include(self, item: Tree, parent: PropNode) -> None:
        tok = item.children[1]
        assert isinstance(tok, Token)
        name = decode_token(str(tok))
        loc = self.loc(tok)
        path = Path(name)
        if not path.is_absolute():
            path = self.folder / path
        resolved = Path(os.path.normpath(path.absolute()))
        if not resolved.is_file():
            raise SconeError(f"cannot find included file '{name}'", loc,
                             f"looked for {resolved}; include paths are relative to the including file")
        if resolved in self.include_stack:
            chain = " -> ".join(p.name for p in (*self.include_stack, resolved))
            raise SconeError(f"include cycle: {chain}", loc, "remove one of the includes")
        if len(self.include_stack) >= MAX_INCLUDE_DEPTH:
            raise SconeError("includes nested too deeply", loc)
        sub = _read_file(resolved, self.include_stack + (resolved,), self.included)
        parent.children.extend(sub.children)
        self.included.append(resolved)


def _read_file(path: Path, include_stack: tuple[Path, ...], included: list[Path]) -> PropNode:
    text = read_text_file(path, "text file in SCONE's format (.scone, .zml, .hfd)")
    return _parse(text, path, include_stack, included)


def _parse(text: str, file: Path | None, include_stack: tuple[Path, ...], included: list[Path]) -> PropNode:
    fname = str(file) if file is not None else None
    register_source(fname, text)
    try:
        tree = grammar().parse(text)
    except UnexpectedInput as err:
        raise _friendly_syntax_error(err, text, fname) from None
    return _FileReader(file, include_stack, included).read(tree)


# ----------------------------------------------------------------------------------------------------------------
# legacy INCLUDE nodes


def _merge(node: PropNode, other: PropNode) -> None:
    """SCONE's prop_node::merge without overwrite: existing keys are kept and merged, new keys appended."""
    for o in other.children:
        mine = node.get(o.key)
        if mine is not None:
            _merge(mine, o)
        else:
            node.add(o.copy())


def _resolve_legacy_includes(node: PropNode, top_file: Path, level: int, included: list[Path]) -> None:
    i = 0
    while i < len(node.children):
        child = node.children[i]
        if child.key != "INCLUDE":
            _resolve_legacy_includes(child, top_file, level, included)
            i += 1
            continue
        file_node = child.get("file")
        if file_node is None or not file_node.value:
            raise child.error("INCLUDE needs a 'file' key", "write INCLUDE { file = other.zml }", at_key=True)
        merge_node = child.get("merge_children")
        merge = merge_node is not None and merge_node.value in ("1", "true", "yes")
        path = Path(os.path.normpath((top_file.parent / file_node.value).absolute()))
        if level + 1 >= MAX_INCLUDE_DEPTH:
            raise file_node.error("exceeded the maximum INCLUDE depth; check for loops in includes")
        if not path.is_file():
            raise file_node.error(f"cannot find included file '{file_node.value}'",
                                  f"looked for {path}; INCLUDE paths are relative to the scenario file")
        sub = _load_with_legacy(path, level + 1, included)
        if len(sub.children) != 1:
            raise file_node.error(f"included file '{file_node.value}' must have a single root node "
                                  f"(it has {len(sub.children)})")
        included.append(path)
        del node.children[i]
        if merge:
            _merge(node, sub.children[0])
            i = 0  # SCONE restarts the scan after a merge
        else:
            node.children.insert(i, sub.children[0])


def _load_with_legacy(path: Path, level: int, included: list[Path]) -> PropNode:
    root = _read_file(path, (path,), included)
    _resolve_legacy_includes(root, path, level, included)
    return root


# ----------------------------------------------------------------------------------------------------------------
# public API


def parse_string(text: str, file: str | Path | None = None) -> PropNode:
    """Parse ZML text. Includes are resolved relative to ``file`` (or the working directory)."""
    path = Path(os.path.normpath(Path(file).absolute())) if file is not None else None
    included: list[Path] = []
    root = _parse(text, path, (path,) if path else (), included)
    if path is not None:
        _resolve_legacy_includes(root, path, 0, included)
    return root


def load_file(path: str | Path, included_files: list[Path] | None = None) -> PropNode:
    """Load a ``.scone`` / ``.zml`` / ``.hfd`` file with all its includes.

    ``included_files``, when given, receives the path of every included file (SCONE copies them to results).
    """
    p = Path(path)
    if not p.is_file():
        raise SconeError(f"cannot find file '{path}'", None,
                         "check the path (it is relative to the current directory)")
    p = Path(os.path.normpath(p.absolute()))
    included = included_files if included_files is not None else []
    hit = _LOADED.get(p)
    if hit is not None and hit[0] == _stamps([p, *hit[2]]):
        included.extend(hit[2])
        return hit[1].copy()
    mine: list[Path] = []
    root = _load_with_legacy(p, 0, mine)
    included.extend(mine)
    if len(_LOADED) >= 256:
        _LOADED.clear()
    _LOADED[p] = (_stamps([p, *mine]), root.copy(), list(mine))
    return root


#: load_file's parsed trees by file: (modification stamps of the file and its includes, a pristine copy, the
#: included files). An optimisation builds every simulation of every generation from the same files; parsing them
#: took most of a generation's set-up time.
_LOADED: dict[Path, tuple] = {}


def _stamps(paths: list[Path]) -> tuple:
    out: list[tuple[str, int | None, int | None]] = []
    for f in paths:
        try:
            st = f.stat()
            out.append((str(f), st.st_mtime_ns, st.st_size))
        except OSError:
            out.append((str(f), None, None))
    return tuple(out)
