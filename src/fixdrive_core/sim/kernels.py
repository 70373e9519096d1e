"""Numba kernels for the tick loop (docs/simulator.md §7).

The engine calls ``observe`` (poses, box distances, scene rows, ego gaps, priority and jam),
the planner ``path_ahead`` (path tests and the agents ahead) and ``static_blocker``, the
agents ``idm_prepare`` / ``idm_step`` (envelope, lanes, leaders, stop lines, IDM, MOBIL) and
``integrate_agents``, a program's sensing ``sector_scan``. Each kernel has a plain numpy or
Python counterpart it is tested against, bit for bit where the record depends on it
(``geometry.box_distances``, ``numpy.interp``, the reference formulations of
``tests/fixdrive_core/sim_reference.py``, the planner's among them); they exist because a tick touches every agent several times and the
per-call cost of small numpy operations dominated the run time. No ``fastmath``, so no fused
multiply-adds: the same operations in the same order give the same bits. Compiled lazily on
the first call, never at import, and kept in stlrobust's on-disk kernel cache under the
namespace ``fixdrive-sim`` (keyed on every source file of this package, ``stlrobust.kernel_cache``);
``warm_up`` compiles (or loads) them before a process pool forks.
"""

from __future__ import annotations

import ctypes
import math
import sys
from pathlib import Path

import numpy as np
from llvmlite import binding as llvm
from numba import types
from stlrobust.kernel_cache import Namespace
from stlrobust.kernel_cache import jit as cached_jit

__all__ = [
    "agent_poses", "ego_distances", "leaders", "path_scan", "priority_scan", "integrate_agents", "ego_gaps", "idm_ratio",
    "idm_accel", "idm_prepare", "idm_step", "interp_one", "libm_pow", "observe", "path_ahead", "scene_rows", "sector_scan",
    "static_blocker", "warm_up",
]

# libm's pow, called as a function: Python's ``float ** int`` is libm's pow(x, float(n)), which
# differs from x * x in the last bit for about 0.1 % of arguments (glibc's pow is not correctly
# rounded), and numba's own ``**`` may be rewritten into multiplications for a constant exponent.
# The symbol is looked up in the running process, so it is the pow the interpreter itself calls
# (and no library search runs at import).
# On Windows the process has no global symbol table; Python's floats call the C runtime's pow.
# The kernels call it by a symbol name of their own, registered with LLVM's symbol table in
# every process before any kernel is compiled or loaded (a ctypes function object would be a
# "dynamic global", which numba refuses to cache; the name ``pow`` itself would let LLVM treat
# it as the C library function and rewrite calls with constant exponents).
_pow = (ctypes.CDLL("ucrtbase") if sys.platform == "win32" else ctypes.CDLL(None)).pow
llvm.add_symbol("fixdrive_sim_libm_pow", ctypes.cast(_pow, ctypes.c_void_p).value)
libm_pow = types.ExternalFunction("fixdrive_sim_libm_pow", types.float64(types.float64, types.float64))

SIM = Namespace("fixdrive-sim", Path(__file__).resolve().parent)
_jit = cached_jit(SIM)


@_jit
def _interp_at(g: float, xp: np.ndarray, k: int) -> tuple[int, float]:
    """Index k (xp[k] <= g < xp[k+1], clamped) and the fraction between them."""
    n = len(xp)
    if g <= xp[0]:
        return 0, 0.0
    if g >= xp[n - 1]:
        return n - 2, 1.0
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xp[mid] <= g:
            lo = mid
        else:
            hi = mid
    return lo, (g - xp[lo]) / (xp[lo + 1] - xp[lo])


@_jit
def agent_poses(g, table_g, table_x, table_y, table_h, table_es, table_el, table_al, lat, out):
    """Pose of every agent at global arc length ``g`` with lateral offset ``lat``.

    ``out`` is an (n, 6) array: x, y, heading, route s, route lateral (shifted by the agent's
    own offset along its alignment), alignment; linear interpolation as ``numpy.interp``.
    """
    for i in range(len(g)):
        k, f = _interp_at(g[i], table_g, 0)
        x = table_x[k] + f * (table_x[k + 1] - table_x[k])
        y = table_y[k] + f * (table_y[k + 1] - table_y[k])
        h = table_h[k] + f * (table_h[k + 1] - table_h[k])
        es = table_es[k] + f * (table_es[k + 1] - table_es[k])
        el = table_el[k] + f * (table_el[k + 1] - table_el[k])
        al = table_al[k] + f * (table_al[k + 1] - table_al[k])
        out[i, 0] = x - lat[i] * math.sin(h)
        out[i, 1] = y + lat[i] * math.cos(h)
        out[i, 2] = h
        out[i, 3] = es
        out[i, 4] = el + al * lat[i]
        out[i, 5] = al


@_jit
def _corners(x, y, h, length, width, out):
    c, s = math.cos(h), math.sin(h)
    hl, hw = 0.5 * length, 0.5 * width
    sx = (1.0, -1.0, -1.0, 1.0)
    sy = (1.0, 1.0, -1.0, -1.0)
    for k in range(4):
        ax, ay = sx[k] * hl, sy[k] * hw
        out[k, 0] = x + ax * c - ay * s
        out[k, 1] = y + ax * s + ay * c


@_jit
def _seg_dist(px, py, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    den = dx * dx + dy * dy
    t = 0.0
    if den > 1e-12:
        t = ((px - ax) * dx + (py - ay) * dy) / den
        t = min(max(t, 0.0), 1.0)
    qx, qy = ax + t * dx - px, ay + t * dy - py
    return math.sqrt(qx * qx + qy * qy)


@_jit
def _separated(a, b):
    # separating axis test over the two edge normals of each rectangle
    for poly in range(2):
        p = a if poly == 0 else b
        for e in range(2):
            nx = p[e + 1, 0] - p[e, 0]
            ny = p[e + 1, 1] - p[e, 1]
            amin, amax, bmin, bmax = 1e300, -1e300, 1e300, -1e300
            for k in range(4):
                va = a[k, 0] * nx + a[k, 1] * ny
                vb = b[k, 0] * nx + b[k, 1] * ny
                amin, amax = min(amin, va), max(amax, va)
                bmin, bmax = min(bmin, vb), max(bmax, vb)
            if amax < bmin or bmax < amin:
                return True
    return False


@_jit
def ego_distances(ex, ey, eh, el, ew, ax, ay, ah, alen, awid, out):
    """Polygon distance between the ego box and each agent box (0 when they overlap) into ``out``."""
    e = np.empty((4, 2))
    o = np.empty((4, 2))
    _corners(ex, ey, eh, el, ew, e)
    for i in range(len(ax)):
        _corners(ax[i], ay[i], ah[i], alen[i], awid[i], o)
        if not _separated(e, o):
            out[i] = 0.0
            continue
        best = 1e300
        for k in range(4):
            k2 = (k + 1) % 4
            for j in range(4):
                best = min(best, _seg_dist(o[j, 0], o[j, 1], e[k, 0], e[k, 1], e[k2, 0], e[k2, 1]))
                best = min(best, _seg_dist(e[j, 0], e[j, 1], o[k, 0], o[k, 1], o[k2, 0], o[k2, 1]))
        out[i] = best


@_jit
def leaders(s, v, lane, length, same_group, same_movement, approach_end, far, gap_out, v_out):
    """Gap to and speed of the nearest agent ahead in the same lane of the same road, per agent.

    Agents of different movements share a lane only on the approach (before the junction).
    The twin of ``leaders`` in tests/fixdrive_core/sim_reference.py.
    """
    n = len(s)
    for i in range(n):
        best = far
        vb = 0.0
        for j in range(n):
            if i == j or not same_group[i, j] or lane[i] != lane[j]:
                continue
            ds = s[j] - s[i]
            if ds <= 0.0:
                continue
            if not same_movement[i, j] and not (s[i] < approach_end[i] and s[j] < approach_end[j] + 5.0):
                continue
            g = ds - 0.5 * (length[i] + length[j])
            if g < best:
                best = g
                vb = v[j]
        gap_out[i] = best
        v_out[i] = vb


@_jit
def path_scan(s, d, d_target, rate, ego_len, ego_wid, lat_buffer, static_speed, safety_range, es, el, al, v, length, width, in_path, ahead, beside):
    """The planner's per-agent path tests (planner.py step 2), the twin of ``sim_reference.path_scan`` in the tests.

    Fills ``in_path`` (the agent meets the planned lateral path), ``ahead`` (in the path and
    not behind the ego) and ``beside`` (0 none, 1 a static, 2 a moving obstacle within the
    nudge range beside the ego); returns whether any agent is ahead in the path.
    """
    anything = False
    for i in range(len(es)):
        ds = es[i] - s
        reach = rate * max(ds, 0.0)
        shift = min(max(d_target - d, -reach), reach)
        half_w = 0.5 * (ego_wid + width[i])
        half_l = 0.5 * (ego_len + length[i])
        aligned = abs(al[i]) > 0.7
        ip = aligned and abs(el[i] - (d + shift)) - half_w < lat_buffer
        in_path[i] = ip
        ahead[i] = ip and ds > -half_l + 0.5
        anything = anything or ahead[i]
        gap = abs(el[i] - d) - half_w
        if aligned and abs(ds) < half_l + 2.0 and gap > 0.0 and gap < safety_range:
            beside[i] = 1 if v[i] < static_speed else 2
        else:
            beside[i] = 0
    return anything


@_jit
def path_ahead(
    s, d, d_target, rate, ego_len, ego_wid, lat_buffer, static_speed, safety_range, stop_distance, es, el, al, v, length, width,
    in_path, ahead, beside, fence_kind, fence_value,
):
    """``path_scan``, then what the planner's step 2 takes from it (planner.py, the twin of its
    loop over the agents ahead in the path, in agent order):

    returns (any ahead, nudge code: 0 none beside, 1 a static one, 2 only moving ones,
    the followed agent or -1, its gap, the number of fences). The followed agent is the first
    of the nearest same-direction moving agents ahead, its gap (es − s) − ½ (L + length);
    a static agent ahead gives a fence kind 0 at es − ½ length − ``stop_distance`` − ½ L, an
    oncoming one a fence kind 1 with value gap − ``stop_distance`` (the caller adds it to s,
    clamped at 0, keeping the types the record has always had).
    """
    anything = path_scan(s, d, d_target, rate, ego_len, ego_wid, lat_buffer, static_speed, safety_range, es, el, al, v, length, width, in_path, ahead, beside)
    nudge = 0
    for i in range(len(es)):
        if beside[i] == 1:
            nudge = 1
            break
        if beside[i] == 2:
            nudge = 2
    follow = -1
    follow_g = 0.0
    n_fences = 0
    if anything:
        for j in range(len(es)):
            if not ahead[j]:
                continue
            g = (es[j] - s) - 0.5 * (ego_len + length[j])
            if v[j] < static_speed:
                fence_kind[n_fences] = 0
                fence_value[n_fences] = es[j] - 0.5 * length[j] - stop_distance - 0.5 * ego_len
                n_fences += 1
            elif al[j] < 0:
                fence_kind[n_fences] = 1
                fence_value[n_fences] = g - stop_distance
                n_fences += 1
            elif follow < 0 or g < follow_g:
                follow = j
                follow_g = g
    return anything, nudge, follow, follow_g, n_fences


@_jit
def static_blocker(s, lat_buffer, ego_wid, static_speed, es, el, al, v, width):
    """The lane borrow's blocking obstacle (planner ``_lane_borrow``, the twin of
    ``sim_reference.static_blocker`` in the tests): the nearest agent ahead (es > s) that is static, aligned
    (|align| > 0.7) and within ``lat_buffer`` of the ego's lane centre line by its edge, the
    first of them on a tie; -1 when there is none."""
    best = -1
    best_ds = 0.0
    for i in range(len(es)):
        ds = es[i] - s
        if v[i] < static_speed and abs(el[i]) - 0.5 * (ego_wid + width[i]) < lat_buffer and abs(al[i]) > 0.7 and ds > 0:
            if best < 0 or ds < best_ds:
                best = i
                best_ds = ds
    return best


@_jit
def priority_scan(ex, ey, heading, c, s_, turning, ax, ay, ah, v, types):
    """The array tests of ``engine._priority`` (the twin of ``priority`` in tests/fixdrive_core/sim_reference.py): (npc, ped).

    While turning, a moving vehicle crossing (heading difference in (π/4, 3π/4)) within 30 m
    ahead, or a pedestrian within 10 m not behind; always, a vehicle or pedestrian within
    5.5 m ahead and 2 m laterally. ``math.hypot`` and ``%`` here are the same operations as
    ``numpy.hypot`` and ``numpy.remainder`` (libm's hypot; Python's floor modulo).
    """
    npc = False
    ped = False
    two_pi = 2 * math.pi
    for i in range(len(ax)):
        dx = ax[i] - ex
        dy = ay[i] - ey
        lon = dx * c + dy * s_
        latd = -dx * s_ + dy * c
        rng = math.hypot(dx, dy)
        t = types[i]
        if turning:
            diff = abs((ah[i] - heading + math.pi) % two_pi - math.pi)
            if diff > math.pi / 4 and diff < 3 * math.pi / 4 and lon > 0 and rng < 30.0 and t == 0 and v[i] > 0.5:
                npc = True
            if t == 1 and rng < 10.0 and lon > -2.0:
                ped = True
        if lon > 0 and abs(latd) < 2.0 and rng < 3.0 + 2.5:
            if t == 0:
                npc = True
            elif t == 1:
                ped = True
    return npc, ped


@_jit
def integrate_agents(s, v, a, lat, lat_target, path_len, dt, lat_step):
    """One trapezoidal step of every agent, in place (the twin of ``integrate`` in tests/fixdrive_core/sim_reference.py).

    Speeds never go below 0 and stop at the end of the path; the lateral offset moves
    towards its target by at most ``lat_step``. The same operations in the same order as
    the array formulation (no fused multiply-adds without ``fastmath``), so the same bits.
    """
    for i in range(len(s)):
        vn = v[i] + a[i] * dt
        if vn < 0.0:
            vn = 0.0
        si = s[i] + 0.5 * (v[i] + vn) * dt
        if si > path_len[i]:
            si = path_len[i]
        s[i] = si
        v[i] = 0.0 if si >= path_len[i] else vn
        dl = lat_target[i] - lat[i]
        dl = min(max(dl, -lat_step), lat_step)
        lat[i] = lat[i] + dl


@_jit
def ego_gaps(s, d, ego_len, es, el, al, length, lane_w, out):
    """Gap from each agent to the ego when the ego drives ahead of it in its lane (IDM leader), else inf.

    The twin of ``ego_gaps`` in tests/fixdrive_core/sim_reference.py.
    """
    half_lane = 0.5 * lane_w + 0.5
    for i in range(len(es)):
        if al[i] > 0.7 and abs(el[i] - d) < half_lane and es[i] < s:
            g = s - es[i] - 0.5 * (ego_len + length[i])
            out[i] = g if g > 0.01 else 0.01
        else:
            out[i] = math.inf


@_jit
def idm_ratio(v, v0, env, idx, out):
    """v / max(min(v0, curve envelope), 0.1) for the IDM agents ``idx``: the base of IDM's free-road term.

    The 4th power stays with numpy (``AgentState.accelerations``): numpy's vectorised ``pow``
    and libm's differ in the last bit for a few per cent of arguments.
    """
    for k in range(len(idx)):
        i = idx[k]
        v0_eff = min(v0[i], env[i])
        out[k] = v[i] / max(v0_eff, 0.1)


@_jit
def idm_accel(v, gap, v_lead, free_pow, idx, s0, t_gap, comfort, a_max, out):
    """IDM's acceleration ``a_max [1 − (v/v0)^4 − (s*/gap)^2]`` clipped to [−6, a_max], into ``out[idx]``.

    ``free_pow`` is (v/v0)^4 per IDM agent; the twin of ``AgentState._idm``.
    """
    for k in range(len(idx)):
        i = idx[k]
        vi = v[i]
        s_star = s0 + max(0.0, vi * t_gap + vi * (vi - v_lead[k]) / comfort)
        r = s_star / max(gap[k], 0.1)
        acc = a_max * ((1.0 - free_pow[k]) - r * r)
        out[i] = min(max(acc, -6.0), a_max)


@_jit
def interp_one(x, xp, fp):
    """``numpy.interp(x, xp, fp)`` for one x (numpy/_core/src/multiarray/compiled_base.c, ``arr_interp``):
    the same search (the last j with xp[j] <= x), the same end values and the same slope-times-offset
    arithmetic, with its fallback from the other end of the segment when that gives NaN."""
    n = len(xp)
    if x != x:
        return x
    if x > xp[n - 1]:
        return fp[n - 1]
    if x < xp[0]:
        return fp[0]
    lo, hi = 0, n
    while lo < hi:
        mid = lo + ((hi - lo) >> 1)
        if x >= xp[mid]:
            lo = mid + 1
        else:
            hi = mid
    j = lo - 1
    if j == n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    r = slope * (x - xp[j]) + fp[j]
    if r != r:
        r = slope * (x - xp[j + 1]) + fp[j + 1]
        if r != r and fp[j] == fp[j + 1]:
            r = fp[j]
    return r


@_jit
def idm_prepare(
    s, v, lat, route_lane, lane_width_div, g, table_g, env_table, length, same_group, same_movement, approach_end, far,
    ego_gap, ego_speed, v0, idm_idx, sl_pos, sl_agent, sl_line_s, sl_color, sl_sign, sign_served, stopped_s, dt, wait_s,
    lane, gap, v_lead, env_now, g_idm, vl_idm, q,
):
    """The IDM agents' inputs for one tick, the twin of the first half of ``accelerations`` in tests/fixdrive_core/sim_reference.py.

    Fills the curve-speed envelope at each agent's position (``numpy.interp``), the effective
    lane (route lane + ``numpy.rint`` of lat / lane width), the leader gap and speed
    (``leaders``, then the ego where it is nearer), per IDM agent the gap and leader speed with
    the stop lines as virtual stopped leaders (lights red, yellow or unknown when stopping
    needs at most 3 m/s², ``v**2`` as libm's pow; unserved stop signs, served after
    ``wait_s`` stopped within 2 m), and into ``q`` the base of IDM's free-road term,
    v / max(min(v0, envelope), 0.1) (``idm_ratio``; its 4th power stays with numpy).

    ``sl_*``: per IDM agent with a stop line, its position among the IDM agents, its agent
    index, the line's arc length, its light's colour code this tick (-1: no light) and
    whether it has a stop sign. ``sign_served`` and ``stopped_s`` are updated in place.
    """
    n = len(s)
    for i in range(n):
        env_now[i] = interp_one(g[i], table_g, env_table)
        lane[i] = route_lane[i] + np.rint(lat[i] / lane_width_div[i])
    leaders(s, v, lane, length, same_group, same_movement, approach_end, far, gap, v_lead)
    for i in range(n):
        if ego_gap[i] < gap[i]:
            gap[i] = ego_gap[i]
            v_lead[i] = ego_speed
    for k in range(len(idm_idx)):
        g_idm[k] = gap[idm_idx[k]]
        vl_idm[k] = v_lead[idm_idx[k]]
    for m in range(len(sl_pos)):
        k, i = sl_pos[m], sl_agent[m]
        front = s[i] + 0.5 * length[i]
        d = sl_line_s[m] - front
        if d < -0.5:
            continue
        stop = False
        v_i = v[i]
        c = sl_color[m]
        if c >= 0 and (c == 1 or c == 2 or c == 0):
            stop = libm_pow(v_i, 2.0) / (2 * max(d, 0.05)) <= 3.0 or v_i < 0.1
        elif sl_sign[m] and not sign_served[i]:
            stop = True
            if d < 2.0 and v_i < 0.1:
                stopped_s[i] += dt
                if stopped_s[i] >= wait_s:
                    sign_served[i] = True
                    stop = False
        if stop and d + 0.5 < g_idm[k]:
            g_idm[k] = max(d + 0.5, 0.01)
            vl_idm[k] = 0.0
    idm_ratio(v, v0, env_now, idm_idx, q)


@_jit
def _idm_one(v, gap, v_lead, v0, s0, t_gap, comfort, a_max):
    """The IDM acceleration of one vehicle (``idm_one`` of tests/fixdrive_core/sim_reference.py): Python's ``**`` is libm's pow."""
    s_star = s0 + max(0.0, v * t_gap + v * (v - v_lead) / comfort)
    acc = a_max * (1.0 - libm_pow(v / max(v0, 0.1), 4.0) - libm_pow(s_star / max(gap, 0.1), 2.0))
    return min(max(acc, -6.0), a_max)


@_jit
def idm_step(
    v, gap_idm, vl_idm, free_pow, idx, s0, t_gap, comfort, a_max, static, a,
    mobil_now, s, length, lat, lat_target, lane, gap, v_lead, v0, env_now, lane_width, lane_count, same_group, mobil, idm,
    a_prev, lookahead, threshold, politeness, b_safe, far,
):
    """IDM's accelerations into ``a`` (``idm_accel``), MOBIL's lane choice on the ticks it runs, static agents at 0.

    MOBIL is the twin of ``_mobil_step`` in tests/fixdrive_core/sim_reference.py: a vehicle held up by its leader (gap
    below ``lookahead``, leader slower than v0 − 0.5) that is not changing already looks at
    the lane below, then the lane above. A lane with a vehicle within half the two lengths
    + 1 m of it is out; the incentive is its IDM acceleration there minus here (``gap`` and
    ``v_lead``: the leaders without the stop lines), plus ``politeness`` × the new
    follower's change (``a_prev``: last tick's accelerations), and a new follower braking
    harder than ``b_safe`` vetoes the lane. The best gain above ``threshold`` (the first
    lane on a tie) moves ``lat_target`` one lane width.
    """
    idm_accel(v, gap_idm, vl_idm, free_pow, idx, s0, t_gap, comfort, a_max, a)
    if mobil_now:
        n = len(s)
        for i in range(n):
            if not (mobil[i] and idm[i] and gap[i] < lookahead and v_lead[i] < v0[i] - 0.5):
                continue
            if abs(lat[i] - lat_target[i]) > 0.05:
                continue  # already changing
            a_cur = _idm_one(v[i], gap[i], v_lead[i], min(v0[i], env_now[i]), s0, t_gap, comfort, a_max)
            best = 0
            best_gain = threshold
            for step in (-1, 1):
                new_lane = lane[i] + step
                if not (0 <= new_lane and new_lane < lane_count[i]):
                    continue
                blocked = False
                any_ahead = False
                g_new = far
                vl_new = 0.0
                f = -1
                ds_f = 0.0
                for j in range(n):
                    if j == i or not same_group[i, j] or lane[j] != new_lane:
                        continue
                    ds = s[j] - s[i]
                    half = 0.5 * (length[j] + length[i])
                    if abs(ds) < half + 1.0:
                        blocked = True
                        break
                    if ds > 0:
                        gj = ds - half
                        if not any_ahead or gj < g_new:  # the first of the nearest, as argmin
                            g_new = gj
                            vl_new = v[j]
                            any_ahead = True
                    elif f < 0 or ds > ds_f:  # the first of the nearest behind, as argmax
                        f = j
                        ds_f = ds
                if blocked:
                    continue
                gain = _idm_one(v[i], g_new, vl_new, min(v0[i], env_now[i]), s0, t_gap, comfort, a_max) - a_cur
                if f >= 0:
                    g_f = -ds_f - 0.5 * (length[f] + length[i])
                    a_f_new = _idm_one(v[f], g_f, v[i], min(v0[f], env_now[f]), s0, t_gap, comfort, a_max)
                    if a_f_new < -b_safe:
                        continue
                    gain += politeness * (a_f_new - a_prev[f])
                if gain > best_gain:
                    best = step
                    best_gain = gain
            if best != 0:
                lat_target[i] = lat[i] + best * lane_width[i]
    for i in range(len(a)):
        if static[i]:
            a[i] = 0.0


@_jit
def scene_rows(pose, v, dist, horizon_s, out):
    """Per agent the numbers its ``Agent`` in the scene needs, as one (n, 7) array for one ``tolist``:
    x, y, heading, speed, the constant-velocity point ``horizon_s`` ahead (x, y), polygon distance.

    ``x + v cos(h) · horizon`` as the array formulation computes it (libm's cos, no fused
    multiply-add), so the same bits.
    """
    for i in range(len(v)):
        x, y, h, vi = pose[i, 0], pose[i, 1], pose[i, 2], v[i]
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = h
        out[i, 3] = vi
        out[i, 4] = x + vi * math.cos(h) * horizon_s
        out[i, 5] = y + vi * math.sin(h) * horizon_s
        out[i, 6] = dist[i]


@_jit
def sector_scan(ex, ey, eh, front_deg, back_deg, rows, types, static, kmh_per_mps, out):
    """The agent part of ``fixdrive_core.sensing.sensed_state`` from the scene rows (``scene_rows``).

    Sides 0 front, 1 back, 2 left, 3 right by the bearing of the agent's centre; kinds
    vehicle, pedestrian or cyclist, and static obstacle (static or at speed 0, any type).
    ``out`` gets the values of ``sensing.SECTOR_FIELDS`` in that order: per side the smallest
    polygon distance of a vehicle (the first agent on a tie, as the scene loop) and its speed
    in km/h, the same for pedestrians and cyclists, then the static obstacles' distances;
    inf and 0 where there is none. The bearing is computed as sensing computes it (libm's
    atan2; Python's degrees and floor modulo), the speed as ``speed_mps * KMH_PER_MPS``.
    """
    for k in range(16):
        out[k] = math.inf if k % 2 == 0 else 0.0
    for k in range(16, 20):
        out[k] = math.inf
    for i in range(rows.shape[0]):
        bearing = ((math.atan2(rows[i, 1] - ey, rows[i, 0] - ex) - eh) * (180.0 / math.pi) + 180.0) % 360.0 - 180.0
        b = abs(bearing)
        side = 0 if b <= front_deg else (1 if b >= back_deg else (2 if bearing > 0 else 3))
        gap = rows[i, 6]
        v = rows[i, 3]
        t = types[i]
        at = 2 * side if t == 0 else (8 + 2 * side if t == 1 or t == 2 else -1)
        if at >= 0 and gap < out[at]:
            out[at] = gap
            out[at + 1] = v * kmh_per_mps
        if (static[i] or v == 0.0) and gap < out[16 + side]:
            out[16 + side] = gap


@_jit
def observe(
    agent_s, path_offset, path_len, table_g, table_x, table_y, table_h, table_es, table_el, table_al, lat,
    ex, ey, heading, cos_h, sin_h, ego_len, ego_wid, lengths, widths, v, horizon_s, ego_s, ego_d, lane_w, turning, types,
    jam_half_m, g, pose, dist, rows, ego_gap,
):
    """One tick's observation of the agents in one call: the engine's sequence of kernels, fused.

    Into ``g`` the agents' positions on the concatenated path table (offset + min(s, path
    length)), ``pose`` (``agent_poses``), ``dist`` (``ego_distances``), ``rows``
    (``scene_rows``) and ``ego_gap`` (``ego_gaps``, the IDM agents' gap to the ego). Returns
    the smallest distance, LawBreaker's priority flags of the agents (``priority_scan``,
    only when that distance is below 30 m, else False) and how many slow vehicles (< 1 m/s)
    stand within ``jam_half_m`` of the junction centre in both coordinates (``is_jam``).
    Each part is the kernel named, in the same order, so the same bits.
    """
    n = len(agent_s)
    for i in range(n):
        g[i] = path_offset[i] + min(agent_s[i], path_len[i])
    agent_poses(g, table_g, table_x, table_y, table_h, table_es, table_el, table_al, lat, pose)
    ax, ay, ah = pose[:, 0], pose[:, 1], pose[:, 2]
    ego_distances(ex, ey, heading, ego_len, ego_wid, ax, ay, ah, lengths, widths, dist)
    min_dist = math.inf
    for i in range(n):
        if dist[i] < min_dist:
            min_dist = dist[i]
    scene_rows(pose, v, dist, horizon_s, rows)
    ego_gaps(ego_s, ego_d, ego_len, pose[:, 3], pose[:, 4], pose[:, 5], lengths, lane_w, ego_gap)
    npc = False
    ped = False
    if min_dist < 30.0:  # LawBreaker's priority tests look 30 m at most
        npc, ped = priority_scan(ex, ey, heading, cos_h, sin_h, turning, ax, ay, ah, v, types)
    jam = 0
    for i in range(n):
        if abs(ax[i]) <= jam_half_m and abs(ay[i]) <= jam_half_m and types[i] == 0 and v[i] < 1.0:
            jam += 1
    return min_dist, npc, ped, jam


def warm_up() -> None:
    """Compile the kernels now (a forked worker pool then inherits them instead of compiling each).

    The arguments have the types a run passes, because numba compiles one version per array
    layout: a column of the agents' (n, 6) pose array is strided ('A') when there are several
    agents and contiguous ('C') when there is one; the planner's ``path_ahead`` and
    ``static_blocker`` see both, so they are compiled for both (a test checks that runs after
    ``warm_up`` compile nothing more)."""
    one = np.zeros(1)
    tab = np.array([0.0, 1.0])
    agent_poses(one, tab, tab, tab, tab, tab, tab, tab, one, np.empty((1, 6)))
    pose = np.zeros((2, 6))
    es, el, al = pose[:, 3], pose[:, 4], pose[:, 5]
    col = pose[:, 0]
    two = np.zeros(2)
    b2 = np.zeros(2, dtype=np.bool_)
    i2 = np.zeros(2, dtype=np.int64)
    ego_distances(0.0, 0.0, 0.0, 4.7, 2.06, pose[:, 0], pose[:, 1], pose[:, 2], two, two, np.empty(2))
    flag = np.ones((1, 1), dtype=np.bool_)
    leaders(one, one, one, one, flag, flag, one, 1e9, np.empty(1), np.empty(1))
    b = np.zeros(1, dtype=np.bool_)
    path_scan(0.0, 0.0, 0.0, 0.4, 4.7, 2.06, 0.4, 0.5, 1.0, es, el, al, two, two, two, b2, b2.copy(), i2.copy())
    for n, cols in ((2, (es, el, al)), (1, (one, one, one))):  # the planner's columns: strided, or one agent's
        nb = np.zeros(n, dtype=np.bool_)
        ni = np.zeros(n, dtype=np.int64)
        path_ahead(
            0.0, 0.0, 0.0, 0.4, 4.7, 2.06, 0.4, 0.5, 1.0, 6.0, *cols, np.zeros(n), np.zeros(n), np.zeros(n), nb, nb.copy(),
            ni.copy(), ni.copy(), np.empty(n),
        )
        static_blocker(0.0, 0.4, 2.06, 0.5, *cols, np.zeros(n), np.zeros(n))
    integrate_agents(one.copy(), one.copy(), one, one.copy(), one, tab, 0.1, 0.1)
    ego_gaps(0.0, 0.0, 4.7, es, el, al, two, 3.5, np.empty(2))
    i1 = np.zeros(1, dtype=np.int64)
    idm_ratio(one, one, one, i1, np.empty(1))
    idm_accel(one, one, one, one, i1, 2.0, 1.5, 3.4, 1.5, np.empty(1))
    scene_rows(np.zeros((1, 6)), one, one, 5.0, np.empty((1, 7)))
    sector_scan(0.0, 0.0, 0.0, 15.0, 135.0, np.zeros((1, 7)), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.bool_), 3.6, np.empty(20))
    priority_scan(0.0, 0.0, 0.0, 1.0, 0.0, True, col, col, col, two, i2)
    i0 = np.zeros(0, dtype=np.int64)
    observe(
        one, one, tab, tab, tab, tab, tab, tab, tab, tab, one, 0.0, 0.0, 0.0, 1.0, 0.0, 4.7, 2.06, one, one, one, 5.0, 0.0, 0.0,
        3.5, True, i1, 0.0, np.empty(1), np.empty((1, 6)), np.empty(1), np.empty((1, 7)), np.empty(1),
    )
    idm_prepare(
        one, one, one, i1, np.ones(1), one, tab, tab, one, flag, flag, one, 1e9, one, 0.0, one, i1, i0, i0, np.zeros(0), i0,
        np.zeros(0, dtype=np.bool_), b.copy(), one.copy(), 0.1, 1.5, np.empty(1), np.empty(1), np.empty(1), np.empty(1),
        np.empty(1), np.empty(1), np.empty(1),
    )
    idm_step(
        one, one, one, one, i1, 2.0, 1.5, 3.4, 1.5, b, np.zeros(1), True, one, one, one, one.copy(), one, one, one, one, one,
        one, i1, flag, b, b, one, 80.0, 0.2, 0.3, 4.0, 1e9,
    )
