"""The loop templates: kernel values, the pair geometry pass and the fused phase sweeps.

Each function here returns the source of one generated module (see
:mod:`pysph_lite.pipeline.codegen`). The neighbour list they read is a half
list: for particle ``i`` the candidates ``j > i`` are
``nbr[start[i]:start[i+1]]``. The geometry pass keeps the pairs inside the
kernel support (the *active* pairs, ``act[beg[i]:end[i]]``) with their kernel
value ``W`` and ``F = (dW/dr)/r``; every sweep then walks the active pairs,
recomputing only the separation from the positions.
"""

from __future__ import annotations

from collections.abc import Sequence

from . import codegen
from .inlining import field_reads, specialise
from .terms import CORE_FIELDS, Term


def kernel_source(backend: str) -> str:
    """``apply(q, f, df)``: the kernel shape and its derivative at every ``q``."""
    return codegen.header("kernel shape over an array", backend) + '''
_shape = _inner(_inject["shape"])


@_jit
def apply(q, f, df):
    for k in range(q.shape[0]):
        a, b = _shape(q[k])
        f[k] = a
        df[k] = b
'''


def cache_separations(dim: int) -> bool:
    """Whether the geometry pass stores each active pair's separation for the sweeps.

    Reading it back is cheaper than recomputing it (with its periodic image) in
    every sweep; in 3-D the memory (24 bytes per pair, a hundred pairs per
    particle) is not worth it.
    """
    return dim <= 2


def geometry_source(dim: int, periodic: Sequence[bool], backend: str,
                    store_kernel: bool = True) -> str:
    """``geometry(...)``: active pairs from the candidate half list.

    Returns the number of active pairs. With ``count`` it also counts them by second
    member for ``transpose``, which lists them from that end (for the gather sweeps).
    With ``store_kernel`` it also keeps
    ``W = s_w f(r/h)`` and ``F = s_dw f'(r/h)/r`` per pair (else the sweeps
    recompute them: less memory, for 3-D); with :func:`cache_separations` also
    ``DXc[:, q] = x_i - x_j``.
    """
    keep = cache_separations(dim)
    ind = " " * 12
    # With ``count`` the pass also counts the active pairs of each second member j
    # into tbeg[j + 1], for ``transpose``.
    count_zero = ["    if count:", "        for c in range(n + 1):", "            tbeg[c] = 0"]
    lines = [
        codegen.header(f"pair geometry, {dim}-D, periodic {list(periodic)}", backend),
        '_shape = _inner(_inject["shape"])',
        "",
        "",
        "@_jit",
        "def geometry(x, L, start, nbr, inv_h, s_w, s_dw, rc2, beg, end, act, Wc, Fc, DXc,",
        "             tbeg, count):",
        "    n = x.shape[0]",
        *codegen.box_lines(dim, periodic, "    "),
        *count_zero,
        "    q = np.uint64(0)",
        "    for i in range(n):",
        "        beg[i] = q",
        *codegen.row_lines(dim, "        "),
        "        for c in range(start[i], start[i + 1]):",
        "            j = nbr[c]",
        *codegen.separation_lines(dim, periodic, ind),
        f"{ind}if r2 < rc2 and r2 > 0.0:",
        *([f"{ind}    r = math.sqrt(r2)",
           f"{ind}    f, df = _shape(r * inv_h)",
           f"{ind}    Wc[q] = s_w * f",
           f"{ind}    Fc[q] = s_dw * df / r"] if store_kernel else []),
        f"{ind}    act[q] = j",
        *([f"{ind}    DXc[{k}, q] = d{k}" for k in range(dim)] if keep else []),
        f"{ind}    if count:",
        f"{ind}        tbeg[j + 1] += 1",
        f"{ind}    q += np.uint64(1)",
        "        end[i] = q",
        "    return q",
        "",
        "",
        "@_jit",
        "def distances(x, L, start, nbr, out):",
        "    n = x.shape[0]",
        *codegen.box_lines(dim, periodic, "    "),
        "    for i in range(n):",
        *codegen.row_lines(dim, "        "),
        "        for c in range(start[i], start[i + 1]):",
        "            j = nbr[c]",
        *codegen.separation_lines(dim, periodic, ind),
        f"{ind}out[c] = math.sqrt(r2)",
        "",
        "",
        "@_jit",
        "def select(x, L, start, nbr, r, W, dWdr, rc, beg, end, act, Wc, Fc, DXc, tbeg, count):",
        "    # Kernel values computed outside the loops (a kernel with no compiled shape).",
        "    n = start.shape[0] - 1",
        *codegen.box_lines(dim, periodic, "    "),
        *count_zero,
        "    q = np.uint64(0)",
        "    for i in range(n):",
        "        beg[i] = q",
        *codegen.row_lines(dim, "        "),
        "        for c in range(start[i], start[i + 1]):",
        "            if r[c] < rc and r[c] > 0.0:",
        "                j = nbr[c]",
        *codegen.separation_lines(dim, periodic, " " * 16),
        "                act[q] = j",
        "                Wc[q] = W[c]",
        "                Fc[q] = dWdr[c] / r[c]",
        *([f"                DXc[{k}, q] = d{k}" for k in range(dim)] if keep else []),
        "                if count:",
        "                    tbeg[j + 1] += 1",
        "                q += np.uint64(1)",
        "        end[i] = q",
        "    return q",
        "",
        "",
        "@_jit",
        "def transpose(n, beg, end, act, tbeg, tq, tk, keep_q):",
        "    # For every particle j the active pairs (i, j), i < j, in the order of i:",
        "    # tq[tbeg[j]:tbeg[j+1]] their indices (if keep_q), tk[...] the partners i.",
        "    # On entry tbeg[j + 1] holds their number (counted by the geometry pass);",
        "    # it becomes the start of j's entries and then, as they are filled,",
        "    # their end, which is the start of j + 1's.",
        "    run = np.uint64(0)",
        "    for c in range(1, n + 1):",
        "        count = tbeg[c]",
        "        tbeg[c] = run",
        "        run += count",
        "    for i in range(n):",
        "        for q in range(beg[i], end[i]):",
        "            c = act[q] + 1",
        "            t = tbeg[c]",
        "            tk[t] = i",
        "            if keep_q:",
        "                tq[t] = q",
        "            tbeg[c] = t + np.uint64(1)",
        "    return 0",
        "",
    ]
    return "\n".join(lines)


#: Row sums per visit from which a gather pays (``policy=None`` in :func:`gathers`).
#: Measured on the quadratic fit: with 58 (3-D) its phase runs 1.9 times as fast
#: as visited once; with 22 (2-D) the gather is 12 % faster, which listing the
#: pairs from their second member takes back.
GATHER_MIN_SUMS = 32


def gathers(terms: Sequence[Term], dim: int, policy: bool | None = None) -> bool:
    """Whether a sweep of ``terms`` runs as a gather (:func:`sweep_source`).

    It must have pair terms, all of them mirrored, with bodies that can be
    written into the loop. ``policy`` None: then only if they make at least
    :data:`GATHER_MIN_SUMS` row sums per visit between them; True: always;
    False: never.
    """
    pair = [t for t in terms if t.pair is not None]
    if policy is False or not pair or not all(t.mirrored for t in pair):
        return False
    names = {"acc", *CORE_FIELDS, *(name for t in terms for name, _ in t.fields)}
    bodies = [specialise(t.pair, k, dim, names, gather=True) for k, t in enumerate(pair)]
    if any(b is None for b in bodies):
        return False
    return policy is True or sum(len(b.registers) for b in bodies if b) >= GATHER_MIN_SUMS


def row_accumulator(term: Term) -> bool:
    """Whether, in a gather, ``term``'s accumulator is one row reused for every particle.

    In a gather a particle's sums are complete once its own pairs are visited, so
    its ``end`` functions run right away, and the accumulator of a term with
    no ``begin`` (which would fill it for all particles first) needs no row
    per particle: it is zeroed before each particle's pairs. The loops see an
    (N, width) array whose rows share memory (stride 0).
    """
    return term.width > 0 and term.begin is None


def sweep_source(phase: str, terms: Sequence[Term], fields: Sequence[str], dim: int,
                 periodic: Sequence[bool], backend: str, shape: object = None,
                 gather: bool | None = None) -> tuple[str, dict[str, object]]:
    """Source of ``sweep(L, kc, beg, end, act, Wc, Fc, DXc, tbeg, tq, tk, *fields, prm0,
    acc0, ...)``.

    With a kernel ``shape`` the sweep recomputes W and F from the distance
    (``kc = (1/h, s_w, s_dw)``) instead of reading the geometry pass's ``Wc``, ``Fc``.

    Runs every term's ``begin`` (per target particle), then one loop over the
    active pairs calling every ``pair``, then every ``end``. The field arrays
    come in the order of ``fields`` and are gathered into the named tuple
    ``P`` inside the loop (arrays cross into compiled code far faster than a
    tuple of them). Returns the source and the functions to inject.

    A gather (:func:`gathers` with policy ``gather``) visits each pair from
    both ends instead: particle ``i`` walks its pairs ``act[beg[i]:end[i]]``,
    then the pairs ``tq[tbeg[i]:tbeg[i+1]]`` in which it is the second member
    (partners ``tk``; the geometry module's ``transpose`` lists them), and makes only its own
    sums. With no stores into other rows the compiler may vectorise the sums
    across neighbours; the module allows it to reorder them (LLVM's
    ``reassoc``), in an order fixed by the code, so runs repeat bit for bit.
    """
    inject: dict[str, object] = {}
    gather = gathers(terms, dim, gather)
    what = ("gathered " if gather else "") + f"{phase} phase: "
    lines = [codegen.header(what + "; ".join(t.label for t in terms), backend,
                            codegen.GATHER_FASTMATH if gather else codegen.FASTMATH),
             "from collections import namedtuple",
             f"_Fields = namedtuple('Fields', {list(fields)!r})",
             f"GATHER = {gather}  # the sweep visits each pair from both ends"]
    if shape is not None:
        inject["shape"] = shape
        lines.append('_shape = _inner(_inject["shape"])')
    # Pair bodies written into the loop (pipeline.inlining); a field read by any pair
    # function of the loop keeps its i-side sums in memory.
    reads: set[str] | None = set()
    for term in terms:
        if term.pair is not None:
            got = field_reads(term.pair)
            reads = None if got is None or reads is None else reads | (got - {"acc"})
    inlined: dict[int, object] = {}
    for k, term in enumerate(terms):
        if term.pair is not None:
            own = field_reads(term.pair) or {"acc"}
            allowed = set() if reads is None else (set(fields) - reads) | (
                set() if "acc" in own else {"acc"})
            body = specialise(term.pair, k, dim, allowed, gather=gather)
            if body is not None:
                inlined[k] = body
                inject[f"t{k}_pair_source"] = term.pair  # its module decides the cache key
                for name, obj in body.globals:
                    inject[name] = obj
                    wrap = "_inner" if callable(obj) else ""
                    lines.append(f'{name} = {wrap}(_inject["{name}"])')
        for role, fn in term.functions().items():
            if role == "pair" and k in inlined:
                continue
            key = f"t{k}_{role}"
            inject[key] = fn
            lines.append(f'{key} = _inner(_inject["{key}"])')
    field_args = [f"f_{name}" for name in fields]
    term_args = [a for k in range(len(terms)) for a in (f"prm{k}", f"acc{k}")]
    lines += ["", "", "@_jit",
              "def sweep(L, kc, beg, end, act, Wc, Fc, DXc, tbeg, tq, tk, "
              + ", ".join(field_args + term_args) + "):",
              "    P = _Fields(" + ", ".join(field_args) + ")",
              "    x = P.x",
              "    fluid = P.fluid",
              "    n = x.shape[0]"]

    def calls(role: str, ind: str) -> list[str]:
        out = []
        for k, term in enumerate(terms):
            if getattr(term, role) is None:
                continue
            call = f"t{k}_{role}(i, P, prm{k}, acc{k})"
            if term.targets == "fluid":
                out += [f"{ind}if fluid[i]:", f"{ind}    {call}"]
            else:
                out.append(f"{ind}{call}")
        return out

    def per_particle(role: str) -> list[str]:
        found = calls(role, " " * 8)
        return ["    for i in range(n):", *found] if found else []

    lines += per_particle("begin")
    pair_terms = [k for k, t in enumerate(terms) if t.pair is not None]
    if pair_terms:
        ind = " " * 12
        if cache_separations(dim):
            geometry = [f"{ind}d{k} = DXc[{k}, q]" for k in range(dim)]
            geometry.append(f"{ind}r2 = " + " + ".join(f"d{k} * d{k}" for k in range(dim)))
            prelude = []
        else:
            geometry = codegen.separation_lines(dim, periodic, ind)
            prelude = [*codegen.box_lines(dim, periodic, "    ")]
        if shape is not None:
            prelude += ["    inv_h = kc[0]", "    s_w = kc[1]", "    s_dw = kc[2]"]
            values = [f"{ind}f, df = _shape(r * inv_h)", f"{ind}W = s_w * f",
                      f"{ind}F = s_dw * df / r"]
        else:
            values = [f"{ind}W = Wc[q]", f"{ind}F = Fc[q]"]
        registers = [reg for body in inlined.values() for reg in body.registers]
        body = []
        for k in pair_terms:
            if k in inlined:
                body += [f"{ind}{line}" for line in inlined[k].lines]
            else:
                body.append(f"{ind}t{k}_pair(i, j, dx, r, W, F, P, prm{k}, acc{k})")
        visit = [f"{ind}r = math.sqrt(r2)", *values, f"{ind}dx = {codegen.dx_tuple(dim)}",
                 *body]
        rows = [f"        for c in range({t.width}):\n            acc{k}[i, c] = 0.0"
                for k, t in enumerate(terms) if gather and row_accumulator(t)]
        pairs = ["        for q in range(beg[i], end[i]):",
                 "            j = act[q]",
                 *geometry, *visit]
        if gather:
            # The pairs (k, i), k < i, from i's end: the separation x_i - x_k is minus the
            # stored one (exactly), W and F are the pair's.
            back = ([f"{ind}d{k} = -DXc[{k}, q]" for k in range(dim)]
                    + [geometry[-1]] if cache_separations(dim) else geometry)
            need_q = cache_separations(dim) or shape is None
            pairs += ["        for t in range(tbeg[i], tbeg[i + 1]):",
                      *(["            q = tq[t]"] if need_q else []),
                      "            j = tk[t]",
                      *back, *visit]
        lines += [*prelude,
                  "    for i in range(n):",
                  *([] if cache_separations(dim) else codegen.row_lines(dim, "        ")),
                  *rows,
                  *[f"        {name} = 0.0" for name, _ in registers],
                  *pairs]
        lines += [f"        {target} += {name}" for name, target in registers]
    if gather:  # the particle's sums are complete: its ends run now (row_accumulator)
        lines += calls("end", " " * 8)
    else:
        lines += per_particle("end")
    lines += ["    return 0", ""]
    return "\n".join(lines), inject


__all__ = ["GATHER_MIN_SUMS", "gathers", "geometry_source", "kernel_source", "row_accumulator",
           "sweep_source"]
