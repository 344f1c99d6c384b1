"""Reader for the DynaFlex input format as printed in the thesis (section 2.3.3, Appendix A.2.1).

A DynaFlex input file is a Maple script::

    NOofedges:=11;  NOofnodes:=7;  Datum:=7;
    edge[1]:=table([(1)=Y, (2)=[1,2], (3)=AE_R, (4)=table([coords=[r1,0,0]])]);
    edge[4]:=table([(1)=Y, (2)=[7,1], (3)=JE, (4)=RV]);
    edge[7]:=table([(1)=N, (2)=[7,1], (3)=BE_R,
                    (4)=table([inert=[[0,0,0],[0,0,0],[0,0,J1]], mass=m1])]);
    edge[10]:=table([(1)=N, (2)=[7,1], (3)=FDE, (4)=table([type=JD, theta=(0,0,T[1](t))])]);
    edge[20]:=table([(1)=N, (2)=[16,12], (3)=FDE,
                     (4)=table([type=LSD, character=(k20,d20,f20(t))])]);
    edge[25]:=table([(1)=N, (2)=[1,3], (3)=FDE, (4)=table([type=PD, fy=W1, force=gl])]);
    Iedge:=[];

Entry (1) is the tree flag (Y/N), (2) the start and end node, (3) the component type and (4)
its data. Comments run from ``#`` to the end of the line; statements end with ``;`` or ``:``.
"""
from __future__ import annotations

import re

import sympy as sp

from ..errors import GraphError
from .components import (ArmElement, JointDriver, PointForce, RevoluteJoint, RigidBody,
                         SpringDamperActuator, WeldJoint)
from .expressions import to_sympy
from .linear_graph import Edge, LinearGraph

_TOKEN = re.compile(r"\s*(:=|[\[\]\(\),=]|[^\s\[\]\(\),=:;]+)")


class _Tokens:
    """Tokens of one statement with their line numbers."""

    def __init__(self, text, line, source):
        self.items = []
        self.source = source
        pos, ln = 0, line
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if not m or m.end() == pos:
                break
            ln += text.count("\n", pos, m.start(1))
            self.items.append((m.group(1), ln))
            ln += m.group(1).count("\n")
            pos = m.end()
        self.i = 0
        self.end_line = ln

    def peek(self):
        return self.items[self.i][0] if self.i < len(self.items) else None

    def line(self):
        return self.items[min(self.i, len(self.items) - 1)][1] if self.items else self.end_line

    def take(self, expected=None):
        if self.i >= len(self.items):
            raise GraphError(f"unexpected end of statement (expected {expected or 'more'}); "
                             "is the file truncated?", line=self.end_line, source=self.source)
        tok, ln = self.items[self.i]
        if expected is not None and tok != expected:
            raise GraphError(f"expected '{expected}' but found '{tok}'", line=ln,
                             source=self.source)
        self.i += 1
        return tok


def _parse_value(tk):
    """A value: table([...]) -> dict, [..] -> list, (a,b,..) -> tuple, else expression text."""
    tok = tk.peek()
    if tok == "table":
        tk.take()
        tk.take("(")
        tk.take("[")
        items = {}
        while tk.peek() != "]":
            key = _parse_key(tk)
            tk.take("=")
            items[key] = _parse_value(tk)
            if tk.peek() == ",":
                tk.take()
            elif tk.peek() != "]":
                raise GraphError(f"expected ',' or ']' in table, found '{tk.peek()}'",
                                 line=tk.line(), source=tk.source)
        tk.take("]")
        tk.take(")")
        return items
    if tok == "[":
        tk.take()
        items = []
        while tk.peek() != "]":
            items.append(_parse_value(tk))
            if tk.peek() == ",":
                tk.take()
            elif tk.peek() != "]":
                raise GraphError(f"expected ',' or ']' in list, found '{tk.peek()}'",
                                 line=tk.line(), source=tk.source)
        tk.take("]")
        return items
    return _parse_expression(tk)


def _parse_key(tk):
    if tk.peek() == "(":
        tk.take()
        key = tk.take()
        tk.take(")")
        try:
            return int(key)
        except ValueError:
            raise GraphError(f"table index '({key})' is not an integer", line=tk.line(),
                             source=tk.source) from None
    return tk.take()


def _parse_expression(tk):
    """Collect the tokens of an expression up to a top-level ',' ']' or ')'; a parenthesised
    group with top-level commas is a sequence (tuple)."""
    start_line = tk.line()
    if tk.peek() == "(":
        # sequence or parenthesised expression: look ahead for a top-level comma
        depth, j, is_seq = 0, tk.i, False
        while j < len(tk.items):
            t = tk.items[j][0]
            if t in "([":
                depth += 1
            elif t in ")]":
                depth -= 1
                if depth == 0:
                    break
            elif t == "," and depth == 1:
                is_seq = True
            j += 1
        if is_seq:
            tk.take("(")
            items = []
            while tk.peek() != ")":
                items.append(_parse_value(tk))
                if tk.peek() == ",":
                    tk.take()
            tk.take(")")
            return tuple(items)
    parts, depth = [], 0
    while True:
        tok = tk.peek()
        if tok is None:
            if depth:
                raise GraphError("unbalanced brackets; is the file truncated?",
                                 line=tk.end_line, source=tk.source)
            break
        if depth == 0 and tok in (",", "]", ")"):
            break
        if tok in ("(", "["):
            depth += 1
        elif tok in (")", "]"):
            depth -= 1
        parts.append(tk.take())
    if not parts:
        raise GraphError("missing value", line=start_line, source=tk.source)
    return _Expr("".join(parts), start_line)


class _Expr(str):
    """Expression text with the line it came from."""

    def __new__(cls, text, line):
        obj = super().__new__(cls, text)
        obj.line = line
        return obj


def _statements(text, source):
    """Split a Maple script into (statement text, first line) after removing comments."""
    lines = [ln.split("#", 1)[0] for ln in text.splitlines()]
    clean = "\n".join(lines)
    out, start, line, depth = [], 0, 1, 0
    i = 0
    while i < len(clean):
        ch = clean[i]
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        elif ch in ";:" and depth <= 0 and not (ch == ":" and clean[i + 1:i + 2] == "="):
            stmt = clean[start:i]
            if stmt.strip():
                first = line + clean[start:start + len(stmt) - len(stmt.lstrip())].count("\n")
                out.append((stmt.strip(), first))
            line += clean[start:i + 1].count("\n")
            start = i + 1
            depth = 0
        i += 1
    rest = clean[start:]
    if rest.strip():
        first = line + rest[:len(rest) - len(rest.lstrip())].count("\n")
        raise GraphError("statement not terminated by ';' (is the file truncated?): "
                         f"{rest.strip()[:60]!r}", line=first, source=source)
    return out


def _flag(value, number, line, source):
    v = str(value).strip().upper()
    if v in ("Y", "YES", "TRUE"):
        return True
    if v in ("N", "NO", "FALSE"):
        return False
    if v in ("", "A", "AUTO"):
        return None
    raise GraphError(f"tree flag (1)={value} is neither Y nor N", edge=number, line=line,
                     source=source)


def _expr(value, number, controls, source, what):
    line = getattr(value, "line", None)
    if isinstance(value, (list, tuple, dict)):
        raise GraphError(f"{what}: expected an expression, found {value!r}", edge=number,
                         line=line, source=source)
    try:
        return to_sympy(value, controls)
    except ValueError as exc:
        raise GraphError(f"{what}: {exc}", edge=number, line=line, source=source) from None


def _vector(value, number, controls, source, what, size=3):
    if not isinstance(value, (list, tuple)) or len(value) != size:
        raise GraphError(f"{what} must be a list of {size} expressions, found {value!r}",
                         edge=number, line=getattr(value, "line", None), source=source)
    return sp.Matrix([_expr(v, number, controls, source, what) for v in value])


def build_component(ctype, data, number, line, controls, source):
    """The component of one edge from its DynaFlex type (3) and data (4)."""
    ctype = str(ctype).strip()
    if ctype == "AE_R":
        if not isinstance(data, dict) or "coords" not in data:
            raise GraphError("AE_R needs (4)=table([coords=[x,y,z]])", edge=number, line=line,
                             source=source)
        return ArmElement(coords=_vector(data["coords"], number, controls, source, "coords"))
    if ctype == "JE":
        kind = str(data).strip()
        if kind == "RV":
            return RevoluteJoint()
        if kind == "WELD":
            return WeldJoint()
        raise GraphError(f"unknown joint type (4)={kind} (known: RV, WELD)", edge=number,
                         line=line, source=source)
    if ctype == "BE_R":
        if not isinstance(data, dict) or "mass" not in data or "inert" not in data:
            raise GraphError("BE_R needs (4)=table([inert=[[..],[..],[..]], mass=m])",
                             edge=number, line=line, source=source)
        inert = data["inert"]
        if not isinstance(inert, list) or len(inert) != 3:
            raise GraphError("inert must be a 3x3 list", edge=number, line=line, source=source)
        rows = [list(_vector(r, number, controls, source, "inert row")) for r in inert]
        return RigidBody(mass=_expr(data["mass"], number, controls, source, "mass"),
                         inertia=sp.Matrix(rows))
    if ctype == "FDE":
        if not isinstance(data, dict) or "type" not in data:
            raise GraphError("FDE needs (4)=table([type=..., ...])", edge=number, line=line,
                             source=source)
        ftype = str(data["type"]).strip()
        if ftype == "JD":
            return JointDriver(torque=_vector(data.get("theta"), number, controls, source,
                                              "theta"))
        if ftype == "LSD":
            ch = data.get("character")
            if not isinstance(ch, tuple) or len(ch) != 3:
                raise GraphError("LSD needs character=(k, d, f(t))", edge=number, line=line,
                                 source=source)
            k, d, f = (_expr(v, number, controls, source, "character") for v in ch)
            return SpringDamperActuator(stiffness=k, damping=d, actuator=f)
        if ftype == "PD":
            force = [_expr(data.get(c, 0), number, controls, source, c)
                     for c in ("fx", "fy", "fz")]
            frame = str(data.get("force", "gl")).strip()
            if frame not in ("gl", "lo"):
                raise GraphError(f"PD force={frame}: expected gl (global) or lo (local)",
                                 edge=number, line=line, source=source)
            return PointForce(force=sp.Matrix(force),
                              frame="global" if frame == "gl" else "local")
        raise GraphError(f"unknown force driver type={ftype} (known: JD, LSD, PD)",
                         edge=number, line=line, source=source)
    raise GraphError(f"unknown component (3)={ctype} (known: AE_R, JE, BE_R, FDE)",
                     edge=number, line=line, source=source)


def parse_dynaflex(text, name="graph", source=None):
    """Parse DynaFlex input text into a :class:`LinearGraph` (validated, tree not yet built).

    Returns ``(graph, controls)`` where ``controls`` are the names of the time functions
    (``T[1](t)`` -> ``T1``), in order of first appearance.
    """
    counts, edges, controls_seen = {}, {}, []
    controls = set()
    for stmt, line in _statements(text, source):
        tk = _Tokens(stmt, line, source)
        target = tk.take()
        index = None
        if tk.peek() == "[":
            tk.take()
            index = tk.take()
            tk.take("]")
        tk.take(":=")
        value = _parse_value(tk)
        if tk.peek() is not None:
            raise GraphError(f"unexpected '{tk.peek()}' after the value", line=tk.line(),
                             source=source)
        key = target.lower()
        if key == "edge":
            try:
                number = int(index)
            except (TypeError, ValueError):
                raise GraphError(f"edge index '{index}' is not an integer", line=line,
                                 source=source) from None
            if number in edges:
                raise GraphError(f"edge {number} defined twice (first on line "
                                 f"{edges[number].line})", edge=number, line=line, source=source)
            if not isinstance(value, dict):
                raise GraphError("edge must be a table([...])", edge=number, line=line,
                                 source=source)
            for k in (2, 3):
                if k not in value:
                    raise GraphError(f"edge table has no entry ({k})", edge=number, line=line,
                                     source=source)
            nodes = value[2]
            if not isinstance(nodes, list) or len(nodes) != 2:
                raise GraphError(f"(2) must be [start, end], found {nodes!r}", edge=number,
                                 line=line, source=source)
            try:
                start, end = (int(str(n)) for n in nodes)
            except ValueError:
                raise GraphError(f"nodes (2)={nodes} are not integers", edge=number,
                                 line=line, source=source) from None
            before = set(controls)
            component = build_component(value[3], value.get(4), number, line, controls, source)
            controls_seen += sorted(controls - before)
            edges[number] = Edge(number, start, end, component,
                                 _flag(value.get(1, ""), number, line, source), line)
        elif key in ("noofedges", "noofnodes", "datum"):
            try:
                counts[key] = int(str(value))
            except ValueError:
                raise GraphError(f"{target} must be an integer, found {value!r}", line=line,
                                 source=source) from None
        elif key == "iedge":
            if value:
                raise GraphError("independent joint edges (Iedge) are for closed loops, "
                                 "which are not supported", line=line, source=source)
        else:
            raise GraphError(f"unknown statement '{target}'", line=line, source=source)
    for key, label in (("noofnodes", "NOofnodes"), ("noofedges", "NOofedges")):
        if key not in counts:
            raise GraphError(f"{label} is not given", source=source)
    if "datum" not in counts:
        raise GraphError("no Datum (ground node) given", source=source)
    if len(edges) != counts["noofedges"]:
        raise GraphError(f"NOofedges={counts['noofedges']} but {len(edges)} edges defined"
                         " (is the file truncated?)", source=source)
    graph = LinearGraph(n_nodes=counts["noofnodes"], datum=counts["datum"],
                        edges=[edges[k] for k in sorted(edges)], name=name, source=source)
    graph.validate()
    return graph, controls_seen
