"""Run the contact and bond bodies inside a CUDA kernel (Numba's CUDA simulator) and on the
CPU; print the largest difference.  Run in its own process with NUMBA_ENABLE_CUDASIM=1."""
import math
import os
import sys
import warnings

assert os.environ.get("NUMBA_ENABLE_CUDASIM") == "1"
warnings.simplefilter("ignore")          # NumPy uint64 wrap-around warnings of the RNG in Python mode

import numpy as np  # noqa: E402
from numba import cuda  # noqa: E402

from dembpm.physics.bond import bond_step  # noqa: E402
from dembpm.physics.contact import (CF_C, CF_LEN, CF_MR, body_torque, contact_force, hertz_row,  # noqa: E402
                                    hooke_row, limited_spin)

hm_dev = cuda.jit(device=True)(contact_force.py_func)
bs_dev = cuda.jit(device=True)(bond_step.py_func)
ls_dev = cuda.jit(device=True)(limited_spin.py_func)
bt_dev = cuda.jit(device=True)(body_torque)
NC = CF_LEN                              # contact_force's outputs
N = 64
rng = np.random.default_rng(int(sys.argv[1]) if len(sys.argv) > 1 else 0)
A = rng.normal(size=(N, 24))
n = A[:, 0:3] / np.linalg.norm(A[:, 0:3], axis=1, keepdims=True)
A[:, 0:3] = n
ROWS = (hertz_row(7e7, 2.8e7, -0.59, 0.5, 0.1), hooke_row(2e3, 6e2, -0.59, 0.5, 0.1))   # both contact models
BT = (2.0, 5e8, 1.9e8, 2.5e6, 2.5e6, 0.0033, math.inf, math.inf, math.inf, 1.0, 1.0)


def contact_args(a, k):
    return (a[0], a[1], a[2], 1e-6 * (1 + abs(a[3])), 1e-3, 0.8e-3, 4.4e-4, 1e-6,
            a[4] * 0.1, a[5] * 0.1, a[6] * 0.1, a[7] * 50, a[8] * 50, a[9] * 50,
            a[10] * 0.1, a[11] * 0.1, a[12] * 0.1, a[13] * 50, a[14] * 50, a[15] * 50,
            a[16] * 1e-7, a[17] * 1e-7, a[18] * 1e-7, ROWS[k % 2], 1e-7)


def bond_args(a, k):
    return (2.5e-4 + a[0] * 2e-6, a[1] * 2e-6, a[2] * 2e-6, a[3], a[4], a[5], a[6], a[7], a[8],
            a[9] * 30, a[10] * 30, a[11] * 30, a[12] * 30, a[13] * 30, a[14] * 30, 5e-8, 2.5e-4, 2.5e-4,
            BT, (a[15] * 1e-8, a[16] * 1e-8, a[17] * 1e-8, a[18] * 1e-9, a[19] * 1e-9, a[20] * 1e-9,
                 a[21] * 1e-9, 0.0, 0.0), 7, k, True)


def spin_args(a):        # spins, kicks and rolling parts of every regime: full, cut, none
    return (a[0] * 20, a[1] * 20, a[2] * 20, a[3] * 5, a[4] * 5, a[5] * 5, abs(a[6]) * 30)


@cuda.jit
def gpu(A, outc, outb, outs, outt):
    i = cuda.grid(1)
    if i < A.shape[0]:
        a = A[i]
        r = hm_dev(*contact_args(a, i))
        for q in range(NC):
            outc[i, q] = r[q]
        tq = bt_dev(1e-3, r[CF_C.start], r[CF_C.start + 1], r[CF_C.start + 2], r[CF_MR], a[7] * 50, a[8] * 50, a[9] * 50)
        for q in range(4):
            outt[i, q] = tq[q]
        u = ls_dev(*spin_args(a))
        for q in range(3):
            outs[i, q] = u[q]
        s = bs_dev(*bond_args(a, i))
        for q in range(20):
            outb[i, q] = s[q]


outc = np.zeros((N, NC))
outb = np.zeros((N, 20))
outs = np.zeros((N, 3))
outt = np.zeros((N, 4))
gpu[2, 32](A, outc, outb, outs, outt)
refc = np.array([contact_force(*contact_args(A[i], i)) for i in range(N)])   # compiled CPU bodies
reft = np.array([body_torque(1e-3, *refc[i, CF_C], refc[i, CF_MR], *(A[i, 7:10] * 50)) for i in range(N)])
refb = np.array([bond_step(*bond_args(A[i], i)) for i in range(N)])
refs = np.array([limited_spin(*spin_args(A[i])) for i in range(N)])
print("max_rel_diff", max(np.max(np.abs(outc - refc) / (np.abs(refc) + 1e-300)),
                          np.max(np.abs(outb - refb) / (np.abs(refb) + 1e-300)),
                          np.max(np.abs(outs - refs) / (np.abs(refs) + 1e-300)),
                          np.max(np.abs(outt - reft) / (np.abs(reft) + 1e-300))))
print("broken", int(np.sum(refb[:, 0] > 0)), "intact", int(np.sum(refb[:, 0] == 0)))
print("bitwise_equal", bool(np.array_equal(outc, refc) and np.array_equal(outb, refb) and np.array_equal(outs, refs)
                                     and np.array_equal(outt, reft)))
