"""IPOPT (casadi's, MUMPS included) on a ``solvers.nlp.Nlp``: its functions as numpy callbacks on
casadi's raw buffers, its options, and the solvers already built.

Building the casadi solver (four callbacks and ``nlpsol``) took 3.7 ms on the paper's task, a tenth of its
whole solve; it depends on the NLP's size and sparsity and the options only, not on its values. So a
built solver is kept (``solver``: up to ``KEEP``, least recently used out) and given the next NLP of the
same structure: a sweep of K_T, a front's time limits, a task solved again. Only small NLPs' solvers are
kept (on a large one the build is a sliver of the solve), and a kept solver is taken out while it runs,
so two threads never share one.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import threading
from collections import OrderedDict
from pathlib import Path

import numpy as np

from .nlp import Nlp

SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
KEEP = 8                         # built solvers kept for NLPs of the same structure
KEEP_NONZEROS = 100_000          # ... of NLPs this small (in Jacobian and Hessian nonzeros): where building
                                 # is a visible part of a solve, and the kept patterns stay a few MB

_kept: OrderedDict = OrderedDict()
_lock = threading.Lock()


def _callback(name: str, inputs, outputs):
    """A casadi Function computed in numpy on the raw nonzero buffers (no copies).

    inputs: (name, casadi Sparsity) pairs; outputs: (name, Sparsity, function of the inputs) triples, each
    computed only when IPOPT asks for it.
    """
    import casadi as ca

    class Oracle(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct(name, {"enable_fd": False})

        def get_n_in(self):
            return len(inputs)

        def get_n_out(self):
            return len(outputs)

        def get_name_in(self, i):
            return inputs[i][0]

        def get_name_out(self, i):
            return outputs[i][0]

        def get_sparsity_in(self, i):
            return inputs[i][1]

        def get_sparsity_out(self, i):
            return outputs[i][1]

        def has_eval_buffer(self):
            return True

        def eval_buffer(self, arg, res):
            ins = [np.zeros(sp.nnz()) if a is None else np.frombuffer(a, dtype=np.float64)
                   for a, (_, sp) in zip(arg, inputs)]
            for r, (_, _, fun) in zip(res, outputs):
                if r is not None:
                    np.frombuffer(r, dtype=np.float64)[:] = fun(*ins)
            return 0

    return Oracle()


def _progress_callback(nx: int, ng: int, say):
    """A CasADi iteration callback: ``say(f, x, g)`` at every IPOPT iteration; a nonzero return stops IPOPT."""
    import casadi as ca

    class Progress(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("progress", {"enable_fd": False})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(ng)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            return [say(float(arg[1]), np.asarray(arg[0]).ravel(), np.asarray(arg[2]).ravel())]

    return Progress()


class Solver:
    """IPOPT on an ``Nlp`` (``self.nlp``, which may be swapped for one of the same structure), its functions
    given by numpy callbacks; ``solve(x0)`` -> (x, iterations, status)."""

    def __init__(self, nlp: Nlp, tol: float, max_iter: int, iteration=None, obj_scale: float = 1.0,
                 mu_init: float = 0.1):
        import casadi as ca

        self.nlp = nlp
        nx, ng = nlp.nx, nlp.ng
        X, P = ("x", ca.Sparsity.dense(nx, 1)), ("p", ca.Sparsity.dense(0, 1))
        F, G = ca.Sparsity.dense(1, 1), ca.Sparsity.dense(ng, 1)
        jac = ca.Sparsity(ng, nx, nlp.jac_colind.tolist(), nlp.jac_row.tolist())
        hess = ca.Sparsity(nx, nx, nlp.hess_colind.tolist(), nlp.hess_row.tolist())

        def objective(x, p):
            return self.nlp.objective(x)

        def constraints(x, p):
            return self.nlp.constraints(x)
        # Kept on self: casadi holds the callbacks by reference only.
        self.functions = [
            _callback("nlp", [X, P], [("f", F, objective), ("g", G, constraints)]),
            _callback("grad_f", [X, P], [("f", F, objective), ("grad_f_x", X[1], lambda x, p: self.nlp.gradient(x))]),
            _callback("jac_g", [X, P], [("g", G, constraints), ("jac_g_x", jac, lambda x, p: self.nlp.jacobian(x))]),
            _callback("hess_lag", [X, P, ("lam_f", F), ("lam_g", G)],
                      [("hess_gamma_x_x", hess, lambda x, p, lf, lg: self.nlp.hessian(x, float(lf[0]), lg))])]
        # IPOPT scales f down to a largest gradient of 100 by default; at K_T = 0 (jerk only, gradients
        # ~ d^2 / h^2) that stopped 2e-5 (relative) above the optimum on the circle at n = 1000; 1e4: 3e-8.
        # An iterate whose objective has stopped changing (1e-11 relative) for 3 iterations, with the rows
        # and complementarity met to 1e-10 and 1e-9, is taken: at K_T = 1 the multipliers of degenerate
        # active limits converge slowly (random 6x1000: 13 iterations, 3 s, for no change in f).
        # Per iteration (random task, 400 intervals, K_T = 1, 34 iterations): MUMPS's workspace at 50 % over
        # its estimate instead of 1000 % (IPOPT grows it if a factorisation needs more) took 15 to 20 %
        # off, each factorisation no longer touching ten times its memory; no iterative refinement step
        # unless the residual asks for one, another 15 %; each barrier problem solved to 30 mu instead of
        # 10 mu, 2 or 3 iterations fewer, f the same to 1e-7.
        opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": tol,
                "ipopt.max_iter": max_iter, "ipopt.mu_init": mu_init,
                "ipopt.constr_viol_tol": 1e-10, "ipopt.bound_relax_factor": 0.0,
                "ipopt.acceptable_tol": 1e-6, "ipopt.acceptable_iter": 3, "ipopt.acceptable_obj_change_tol": 1e-11,
                "ipopt.acceptable_constr_viol_tol": 1e-10, "ipopt.acceptable_compl_inf_tol": 1e-9,
                "ipopt.mumps_pivot_order": 6, "ipopt.mumps_mem_percent": 50, "ipopt.nlp_scaling_max_gradient": 1e4,
                "ipopt.min_refinement_steps": 0, "ipopt.barrier_tol_factor": 30.0,
                "ipopt.obj_scaling_factor": obj_scale,
                "grad_f": self.functions[1], "jac_g": self.functions[2], "hess_lag": self.functions[3],
                # casadi's own derivatives of the callbacks do not exist: no multipliers recomputed after.
                "no_nlp_grad": True, "calc_lam_x": False, "calc_f": False, "calc_g": False}
        self.iteration = iteration
        if iteration is not None:           # through self: a kept solver reports to its present caller
            self.functions.append(_progress_callback(nx, ng, lambda f, x, g: self.iteration(f, x, g)))
            opts["iteration_callback"] = self.functions[-1]
        self.solver = ca.nlpsol("largescale", "ipopt", self.functions[0], opts)

    def solve(self, x0: np.ndarray) -> tuple[np.ndarray, int, str]:
        nlp = self.nlp
        with _one_blas_thread():
            sol = self.solver(x0=x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        st = self.solver.stats()
        return np.array(sol["x"]).ravel(), int(st.get("iter_count", 0)), str(st.get("return_status", "?"))


@contextlib.contextmanager
def _one_blas_thread():
    """One thread in the OpenBLAS that casadi ships for MUMPS (threadpoolctl does not know its name), for
    the duration of a solve: on 2 cores its threads spun more than they worked (ur5_torque at 200 intervals,
    K_T = 0.5: 5.2 s instead of 7.3 s, most of the difference system time)."""
    import casadi

    try:                                  # the soname MUMPS links to (the wheel's other names are copies)
        lib = ctypes.CDLL(str(Path(casadi.__file__).parent / "libcasadi-tp-openblas.so.0"))
    except OSError:
        lib = None
    if lib is None or not hasattr(lib, "openblas_set_num_threads"):
        yield
        return
    before = lib.openblas_get_num_threads()
    lib.openblas_set_num_threads(1)
    try:
        yield
    finally:
        lib.openblas_set_num_threads(before)


def _structure(nlp: Nlp) -> str:
    """A key of the NLP's size and sparsity."""
    digest = hashlib.sha256()
    for a in (nlp.jac_colind, nlp.jac_row, nlp.hess_colind, nlp.hess_row):
        digest.update(np.ascontiguousarray(a, dtype=np.int64).tobytes())
    return f"{nlp.nx}:{nlp.ng}:{digest.hexdigest()}"


@contextlib.contextmanager
def solver(nlp: Nlp, tol: float, max_iter: int, iteration=None, obj_scale: float = 1.0, mu_init: float = 0.1):
    """A Solver for ``nlp`` reporting to ``iteration``: a kept one of the same structure and options, else a
    new one; kept again after."""
    small = nlp.jac_nnz + nlp.hess_nnz <= KEEP_NONZEROS
    key = (_structure(nlp), tol, max_iter, obj_scale, mu_init, iteration is not None) if small else None
    with _lock:
        built = _kept.pop(key, None) if small else None
    if built is None:
        built = Solver(nlp, tol, max_iter, iteration, obj_scale, mu_init)
    built.nlp, built.iteration = nlp, iteration
    try:
        yield built
    finally:
        built.nlp = built.iteration = None      # the cache keeps no caller's NLP or closure alive
        if small:
            with _lock:
                _kept[key] = built
                while len(_kept) > KEEP:
                    _kept.popitem(last=False)
