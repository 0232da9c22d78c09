"""Exact NLP derivatives assembled from the derivatives of one collocation point or interval.

The step NLP repeats a few small CasADi Functions over the mesh (one point function and one
interval function per gait domain, :mod:`toe_opt.collocation.transcription`). Differentiating the whole
SX-expanded NLP repeats the symbolic work at every point (the 9-link Hessian had 5.5 million
instructions and took most of a minute); here each small Function is differentiated once:

- a *block* is one mapped call ``Y = F.map(N)(inputs)`` whose inputs are linear in the
  decision vector x (slices of x, ``T / K``): ``z_n = A_n x`` for instance n;
- the rest of the NLP, with every block output replaced by a symbol y, is small and is
  differentiated as SX; the constraints are affine in y with constant coefficients ``C``;
- ``jac_g = J_rest + C blkdiag(dF/dz_n) A`` and ``hess_lag = H_rest + sum_n A_n^T
  hess(mu_n^T F)(z_n) A_n`` with ``mu = C^T lam_g``; both sums are constant sparse maps from
  the mapped per-instance values to the global nonzeros, built once with numpy;
- common subexpressions are removed (``casadi.cse``) before and after differentiating: the
  walker's expressions repeat its segment lengths and angles (4-5x fewer instructions).

The Jacobian and Hessian equal CasADi's own (tests compare them with ``nlpsol``'s on a coarse
mesh); the Functions have the signatures ``nlpsol`` takes for ``grad_f``, ``jac_g`` and
``hess_lag``.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sps


@dataclass
class Block:
    """One mapped call: ``outputs = fn.map(n)(*inputs)`` (MX, one column per instance)."""

    fn: ca.Function
    n: int
    inputs: list
    outputs: list


def _to_scipy(m) -> sps.csc_matrix:
    """A constant CasADi matrix (DM or constant SX) as scipy CSC."""
    dm = m if isinstance(m, ca.DM) else ca.DM(ca.evalf(m))
    sp = dm.sparsity()
    return sps.csc_matrix((np.array(dm.nonzeros(), float), np.array(sp.row()),
                           np.array(sp.colind())), shape=dm.shape)


def _to_dm(m: sps.spmatrix) -> ca.DM:
    m = sps.csc_matrix(m)
    m.sort_indices()
    sp = ca.Sparsity(m.shape[0], m.shape[1], m.indptr.tolist(), m.indices.tolist())
    return ca.DM(sp, m.data.tolist())


def _triplets(sp: ca.Sparsity) -> tuple[np.ndarray, np.ndarray]:
    r, c = sp.get_triplet()
    return np.array(r, dtype=np.int64), np.array(c, dtype=np.int64)


def _expand_rows(mat: sps.csr_matrix, idx: np.ndarray):
    """For every k and every nonzero of row idx[k] of mat: (k, column, value)."""
    counts = np.diff(mat.indptr)[idx]
    k = np.repeat(np.arange(idx.size), counts)
    offs = np.arange(k.size) - np.repeat(np.cumsum(counts) - counts, counts)
    nz = mat.indptr[idx][k] + offs
    return k, mat.indices[nz].astype(np.int64), mat.data[nz]


def _pair_map(left: sps.csr_matrix, li: np.ndarray, right: sps.csr_matrix, ri: np.ndarray):
    """Entry k of a local matrix at (li[k], ri[k]) lands on every global (i, j) with weight
    left[li[k], i] * right[ri[k], j]: returns (i, j, weight, k)."""
    k1, i, w1 = _expand_rows(left, li)
    k2, j, w2 = _expand_rows(right, ri[k1])
    return i[k2], j, w1[k2] * w2, k1[k2]


def _assemble(shape, rest_sp: ca.Sparsity, parts: list, n_local: int, triu=False):
    """Global sparsity and the constant maps from the rest's nonzeros and the mapped local
    values to its nonzeros: ``parts`` are (rows, cols, weights, local value index) arrays."""
    rr, rc = _triplets(rest_sp)
    rows = np.concatenate([rr] + [p[0] for p in parts])
    cols = np.concatenate([rc] + [p[1] for p in parts])
    w = np.concatenate([p[2] for p in parts])
    k = np.concatenate([p[3] for p in parts])
    if triu:
        keep = np.r_[np.ones(rr.size, bool), rows[rr.size:] <= cols[rr.size:]]
        rows, cols = rows[keep], cols[keep]
        w, k = w[keep[rr.size:]], k[keep[rr.size:]]
    lin = cols * shape[0] + rows
    uniq, pos = np.unique(lin, return_inverse=True)
    colind = np.searchsorted(uniq // shape[0], np.arange(shape[1] + 1))
    sp = ca.Sparsity(shape[0], shape[1], colind.tolist(), (uniq % shape[0]).tolist())
    n = rr.size
    t_rest = sps.csc_matrix((np.ones(n), (pos[:n], np.arange(n))), shape=(sp.nnz(), n))
    t_loc = sps.csc_matrix((w, (pos[n:], k)), shape=(sp.nnz(), n_local))
    return sp, t_rest, t_loc


class _LocalBlock:
    """One block's CSE'd forward, Jacobian and Hessian Functions of one instance, and the
    linear map A (instance-major local variables z from x)."""

    def __init__(self, b: Block, x: ca.MX, p: ca.MX, xs: ca.SX, ps: ca.SX):
        self.block = b
        fn = b.fn
        if any(fn.size2_in(j) != 1 for j in range(fn.n_in())):
            raise ValueError(f'{fn.name()}: every input of one instance must be a column')
        dep = [ca.depends_on(inp, x) for inp in b.inputs]
        sym_in = [ca.SX.sym(f'i{j}', fn.size1_in(j)) for j in range(fn.n_in())]
        z = ca.vertcat(*[s for s, d in zip(sym_in, dep) if d])
        self.sizes = [fn.numel_out(o) for o in range(fn.n_out())]
        out = ca.cse(ca.vertcat(*[ca.vec(o) for o in fn.call(sym_in)]))
        mu = ca.SX.sym('mu', out.shape[0])
        jl = ca.cse(ca.jacobian(out, z))
        hl = ca.cse(ca.hessian(ca.dot(mu, out), z)[0])
        name = fn.name()
        self.fwd = ca.Function(f'fwd_{name}', sym_in, [out]).map(b.n)
        self.jac = ca.Function(f'jac_{name}', sym_in, [jl.nz[:]]).map(b.n)
        self.hess = ca.Function(f'hess_{name}', sym_in + [mu], [hl.nz[:]]).map(b.n)
        self.jac_sp, self.hess_sp, self.nz = jl.sparsity(), hl.sparsity(), z.shape[0]
        # z of every instance as a linear function of x (A: rows n * nz + local index)
        cols = [[inp[:, n if inp.shape[1] > 1 else 0] for n in range(b.n)]
                for inp, d in zip(b.inputs, dep) if d]
        zx = ca.vertcat(*[ca.vertcat(*[c[n] for c in cols]) for n in range(b.n)])
        a_jac = ca.jacobian(ca.Function('z', [x, p], [zx]).expand()(xs, ps), xs)
        if ca.depends_on(a_jac, ca.vertcat(xs, ps)):
            raise ValueError(f'{name}: block inputs must be linear in x')
        self.A = sps.csr_matrix(_to_scipy(a_jac))

    def y_of(self, fwd_out: ca.MX) -> ca.MX:
        """The block's part of y (outputs stacked, each column-major) from ``fwd`` values."""
        parts, r = [], 0
        for s in self.sizes:
            parts.append(ca.vec(fwd_out[r:r + s, :]))
            r += s
        return ca.vertcat(*parts)

    def local_output_index(self, y_start: int) -> np.ndarray:
        """Global y index of local output row o of instance n, as an (n, o) array."""
        n = np.arange(self.block.n)[:, None]
        idx, start = [], y_start
        for s in self.sizes:
            idx.append(start + n * s + np.arange(s)[None, :])
            start += s * self.block.n
        return np.concatenate(idx, axis=1)

    def mu_of(self, mu_y: ca.MX, y_start: int) -> ca.MX:
        """Multipliers of the local outputs, one column per instance."""
        cols, start = [], y_start
        for s in self.sizes:
            cols.append(ca.reshape(mu_y[start:start + s * self.block.n], s, self.block.n))
            start += s * self.block.n
        return ca.vertcat(*cols)


class NlpDerivatives:
    """``nlp`` (x, p) -> (f, g) and its derivatives ``grad_f``, ``jac_g``, ``hess_lag``."""

    def __init__(self, x: ca.MX, p: ca.MX, f: ca.MX, g: ca.MX, blocks: list[Block],
                 log=None):
        """``log(str)``: a progress line per differentiated Function (None: quiet)."""
        log = log or (lambda s: None)
        nx, ng = x.shape[0], g.shape[0]
        outs = [o for b in blocks for o in b.outputs]
        ys = [ca.MX.sym(f'y{i}', o.shape) for i, o in enumerate(outs)]
        g_sub, f_sub = ca.graph_substitute([g, f], outs, ys)
        ny = sum(v.numel() for v in ys)
        # the rest of the NLP as SX, y a free input
        rest = ca.Function('rest', [x, p] + ys, [f_sub, g_sub]).expand()
        xs, ps, yv = ca.SX.sym('x', nx), ca.SX.sym('p', p.shape[0]), ca.SX.sym('y', ny)
        y_parts, off = [], 0
        for v in ys:
            y_parts.append(ca.reshape(yv[off:off + v.numel()], v.shape))
            off += v.numel()
        fs, gs = ca.cse(rest(xs, ps, *y_parts))
        jac_rest = ca.cse(ca.jacobian(gs, xs))
        c_mat = ca.jacobian(gs, yv)
        if ca.depends_on(fs, yv):
            raise ValueError('the cost must not depend on a block output')
        if ca.depends_on(jac_rest, yv) or ca.depends_on(c_mat, ca.vertcat(xs, ps, yv)):
            raise ValueError('constraints must be affine in the block outputs with constant '
                             'coefficients')
        lam_f, lam_g = ca.SX.sym('lam_f'), ca.SX.sym('lam_g', ng)
        hess_rest = ca.cse(ca.triu(ca.hessian(lam_f * fs + ca.dot(lam_g, gs), xs)[0]))
        C = _to_scipy(c_mat)                                   # ng x ny
        rest_fg = ca.Function('rest_fg', [xs, ps, yv], [fs, gs])
        rest_grad = ca.Function('rest_grad', [xs, ps], [fs, ca.gradient(fs, xs)])
        rest_jac = ca.Function('rest_jac', [xs, ps], [jac_rest])
        rest_hess = ca.Function('rest_hess', [xs, ps, lam_f, lam_g], [hess_rest])

        mx_lam_f, mx_lam_g = ca.MX.sym('lam_f'), ca.MX.sym('lam_g', ng)
        mu_y = ca.mtimes(_to_dm(C.T), mx_lam_g)
        Ct = sps.csr_matrix(C.T)                             # y -> g rows
        y_all, jparts, hparts, jvals, hvals = [], [], [], [], []
        y_start = j_base = h_base = 0
        log(f'  derivatives: rest of the NLP done, {len(blocks)} blocks to go')
        for bi, b in enumerate(blocks):
            lb = _LocalBlock(b, x, p, xs, ps)
            log(f'  derivatives: {b.fn.name()} ({bi + 1}/{len(blocks)})')
            y_all.append(lb.y_of(lb.fwd(*b.inputs)))
            inst = np.repeat(np.arange(b.n), lb.jac_sp.nnz())
            jo, ja = (np.tile(v, b.n) for v in _triplets(lb.jac_sp))
            y_idx = lb.local_output_index(y_start)[inst, jo]
            r, i, w, k = _pair_map(Ct, y_idx, lb.A, inst * lb.nz + ja)
            jparts.append((r, i, w, k + j_base))
            jvals.append(ca.vec(lb.jac(*b.inputs)))
            j_base += lb.jac_sp.nnz() * b.n
            inst = np.repeat(np.arange(b.n), lb.hess_sp.nnz())
            ha, hb = (np.tile(v, b.n) for v in _triplets(lb.hess_sp))
            i, j, w, k = _pair_map(lb.A, inst * lb.nz + ha, lb.A, inst * lb.nz + hb)
            hparts.append((i, j, w, k + h_base))
            hvals.append(ca.vec(lb.hess(*b.inputs, lb.mu_of(mu_y, y_start))))
            h_base += lb.hess_sp.nnz() * b.n
            y_start += sum(lb.sizes) * b.n
        if y_start != ny:
            raise AssertionError('block outputs and y disagree')

        fx, gx = rest_fg(x, p, ca.vertcat(*y_all))
        sp_j, tj_rest, tj_loc = _assemble((ng, nx), jac_rest.sparsity(), jparts, j_base)
        j_nz = ca.mtimes(_to_dm(tj_rest), rest_jac(x, p).nz[:]) + \
            ca.mtimes(_to_dm(tj_loc), ca.vertcat(*jvals))
        sp_h, th_rest, th_loc = _assemble((nx, nx), hess_rest.sparsity(), hparts, h_base,
                                          triu=True)
        h_nz = ca.mtimes(_to_dm(th_rest), rest_hess(x, p, mx_lam_f, mx_lam_g).nz[:]) + \
            ca.mtimes(_to_dm(th_loc), ca.vertcat(*hvals))
        f_grad = rest_grad(x, p)
        self.nlp = ca.Function('nlp', [x, p], [fx, gx], ['x', 'p'], ['f', 'g'])
        self.grad_f = ca.Function('grad_f', [x, p], list(f_grad), ['x', 'p'],
                                  ['f', 'grad_f_x'])
        self.jac_g = ca.Function('jac_g', [x, p], [gx, ca.MX(sp_j, j_nz)], ['x', 'p'],
                                 ['g', 'jac_g_x'])
        self.hess_lag = ca.Function('hess_lag', [x, p, mx_lam_f, mx_lam_g],
                                    [ca.MX(sp_h, h_nz)], ['x', 'p', 'lam_f', 'lam_g'],
                                    ['triu_hess_gamma_x_x'])

    def functions(self) -> dict[str, ca.Function]:
        return {'nlp': self.nlp, 'grad_f': self.grad_f, 'jac_g': self.jac_g,
                'hess_lag': self.hess_lag}
