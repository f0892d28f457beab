"""The plant's forces as a MuJoCo control callback: muscles, contact, limits and devices computed inside ``mj_step``.

Installed as ``mjcb_control`` while a :class:`~scone_py.plant.plant.Plant` steps, the compiled callback runs the same
kernel as :func:`~scone_py.plant.kernels.plant_forces` for one simulation, on the batch's own worker threads, between
MuJoCo's velocity stage and its actuation stage: exactly where the Python loop computed them (from the position and
velocity stages of the state being stepped). A control step of many integration steps is then one ``Batch.step``
call with no Python per integration step, and the force computation runs in parallel with the rest of the batch.

How a callback finds its simulation: each simulation's ``userdata`` (the models get ``nuserdata = 3``) holds a
marker, the address of its plant's context array and its row in the plant's arrays (see :func:`context`). MuJoCo's
``mjData`` fields are read through their pointers, whose places in the ``mjData`` struct are found once per process
by matching the pointers of a live ``MjData`` (:func:`mjdata_offsets`). Another ``mjData`` (a scratch one made for
recording or analysis) lacks the marker and is left alone.
"""
from __future__ import annotations

import ctypes
import functools
import threading

import mujoco
import numpy as np
from numba import carray, njit

from scone_py.core import compile_share
from scone_py.core.environment import available_cores
from scone_py.core.native import contiguous_readonly
from scone_py.core.native import pointer as _pointer
from scone_py.plant.kernels import plant_forces
from scone_py.plant.probes import probe_values

#: userdata[0] of a simulation the callback computes (any value a model could not hold by chance)
MARKER = 7.3810583e17
#: userdata slots the plant needs
N_USERDATA = 3

#: mjData fields the callback reads or writes, in context order
FIELDS = ("qpos", "qvel", "ctrl", "xfrc_applied", "qfrc_applied", "actuator_length", "site_xpos", "sensordata",
          "xipos", "xanchor", "xaxis", "userdata", "xpos", "xmat", "cvel", "subtree_com")
#: plant arrays in context order: (name, number of dimensions)
ARRAYS = (("excitation", 2), ("activation", 2), ("fiber_length", 2), ("muscle_params", 2), ("muscle_out", 2),
          ("tau", 1), ("tabs", 4), ("hdrs", 3), ("cidx", 1), ("sph_idx", 2), ("sph_prm", 2), ("lim_idx", 2),
          ("lim_prm", 2), ("contact_out", 3), ("limit_out", 2), ("tmp", 2), ("active", 1), ("dev_idx", 2),
          ("dev_prm", 3), ("dev_out", 3), ("mtu_length", 2), ("path_pts", 2), ("path_start", 1), ("path_jnt", 2),
          ("path_moves", 2), ("path_fn", 2), ("mqfrc", 2), ("probe_spec", 2), ("probe_prm", 2), ("probe_idx", 1),
          ("probe_out", 3), ("probe_count", 1), ("ext_body", 1), ("ext_point", 2), ("ext_force", 3))
#: the int64 arrays among them (the others are float64, ``active`` uint8)
_INT_ARRAYS = ("cidx", "sph_idx", "lim_idx", "dev_idx", "path_pts", "path_start", "path_jnt", "path_moves",
               "probe_spec", "probe_idx", "probe_count", "ext_body")
#: context layout: field offsets, model sizes, then per array its address and four dimensions, then flags
_NF = len(FIELDS)
SIZES = ("nq", "nv", "nu", "nbody", "nsite", "nsensordata", "njnt", "n_muscles")
_SZ = _NF
_ARR = _SZ + len(SIZES)
_FLAGS = _ARR + 5 * len(ARRAYS)
FLAGS = ("dt_bits", "opensim_activation", "millard")
CONTEXT_LENGTH = _FLAGS + len(FLAGS)

_SCAN_WORDS = 1 << 17  # at most this many words are searched (MuJoCo 4.0's pointers sit about 160 kB in)


_PROBE = """<mujoco><size nuserdata="3"/><worldbody><body mocap="true"><geom size=".1" contype="0" conaffinity="0"/>
</body><body><joint name="j" type="slide"/><joint name="k" type="hinge"/><geom size=".1"/><site name="s"/></body>
</worldbody><actuator><motor joint="j"/><general joint="k" dyntype="filter" dynprm="0.1"/></actuator>
<sensor><framepos objtype="site" objname="s"/></sensor></mujoco>"""


def _pointer_slots(d: mujoco.MjData, names) -> dict[str, np.ndarray]:
    """Word offsets in d's struct that hold the pointer of each field in names.

    Reads the struct 64 words at a time and stops within 64 words past the last of the fields: more than a hundred
    pointer fields follow them in ``mjData`` (MuJoCo's ``mjdata.h``), so nothing beyond the struct is read. A chunk
    is compared with all the pointers at once (the fields sit about 20000 words in)."""
    fields_at: dict[int, list[str]] = {}  # a pointer -> the fields that start there (empty fields share one)
    for name in names:
        fields_at.setdefault(getattr(d, name).ctypes.data, []).append(name)
    pointers = np.array(sorted(fields_at), dtype=np.int64)
    hits: dict[str, list[int]] = {name: [] for name in names}
    end, chunk, margin = _SCAN_WORDS, 64, 32
    start = 0
    while start < end:
        n = min(chunk, end - start)
        words = np.ctypeslib.as_array((ctypes.c_int64 * n).from_address(d._address + 8 * start))
        found = np.flatnonzero(np.isin(words, pointers))
        if found.size:
            for k in found.tolist():
                for name in fields_at[int(words[k])]:
                    hits[name].append(start + k)
            if all(hits.values()):
                end = min(end, max(h[-1] for h in hits.values()) + margin)
        start += n
    return {name: np.array(h, dtype=np.int64) for name, h in hits.items()}


@functools.lru_cache(maxsize=1)
def _mjdata_offsets() -> tuple[int, ...]:
    """Word offsets (8 bytes) of the FIELDS' pointers inside MuJoCo's ``mjData`` struct.

    Found in a live ``MjData`` of a model where every field and its neighbours are non-empty: a field's pointer is
    also held by the slots of empty fields just before it (they point where it starts) and by the struct's arena
    base pointers, which all come earlier in the struct, so the field's own slot is the last one holding it."""
    probe = mujoco.MjModel.from_xml_string(_PROBE)
    d = mujoco.MjData(probe)
    slots = _pointer_slots(d, FIELDS)
    offs = []
    for name in FIELDS:
        hits = slots[name]
        if hits.size == 0:
            raise RuntimeError(f"mjData.{name} not found in the mjData struct")
        offs.append(int(hits[-1]))
    return tuple(offs)


_offsets_lock = threading.Lock()


def mjdata_offsets() -> tuple[int, ...]:
    """Word offsets (8 bytes) of the FIELDS' pointers inside MuJoCo's ``mjData`` struct (found once per process)."""
    with _offsets_lock:
        return _mjdata_offsets()


def fits(mj: mujoco.MjModel) -> bool:
    """Whether the callback can compute simulations of this model: enough userdata, and every field's pointer
    where :func:`mjdata_offsets` says (checked on a live MjData of the model)."""
    if mj.nuserdata < N_USERDATA:
        return False
    try:
        offs = mjdata_offsets()
    except RuntimeError:
        return False
    d = mujoco.MjData(mj)
    # (an empty field, such as ctrl of a model whose muscle actuators the plant's kernel replaces, is not read)
    return all(getattr(d, name).size == 0 or _word(d, off) == getattr(d, name).ctypes.data
               for name, off in zip(FIELDS, offs))


def _word(d: mujoco.MjData, offset: int) -> int:
    """The 8-byte word at ``offset`` words into d's struct."""
    return int(ctypes.c_int64.from_address(d._address + 8 * offset).value)


def context(plant) -> np.ndarray:
    """The context array of a plant: what the callback needs to compute one of its simulations. The plant keeps it
    (and every array it points to) alive while the callback may run."""
    ctx = np.zeros(CONTEXT_LENGTH, dtype=np.int64)
    ctx[:_NF] = mjdata_offsets()
    mj = plant.mj
    ctx[_SZ:_ARR] = [mj.nq, mj.nv, mj.nu, mj.nbody, mj.nsite, mj.nsensordata, mj.njnt, plant.n_muscles]
    arrays = plant.callback_arrays()
    for i, (name, ndim) in enumerate(ARRAYS):
        a = arrays[name]
        if not a.flags.c_contiguous or a.ndim != ndim:
            raise ValueError(f"callback array {name} must be C-contiguous with {ndim} dimensions")
        expect = np.uint8 if name == "active" else np.int64 if name in _INT_ARRAYS else np.float64
        if a.dtype != expect:
            raise ValueError(f"callback array {name} must be {np.dtype(expect).name}")
        ctx[_ARR + 5 * i] = a.ctypes.data
        ctx[_ARR + 5 * i + 1:_ARR + 5 * i + 1 + ndim] = a.shape
    ctx[_FLAGS] = np.float64(plant.dt).view(np.int64)
    ctx[_FLAGS + 1] = int(plant.opensim_activation)
    ctx[_FLAGS + 2] = int(plant.family_is_millard)
    return ctx


@njit(inline="always", cache=True)
def _field(d_words, ctx, f, n1, n2):
    """mjData field f (index in FIELDS) as a (1, n1, n2) float64 array."""
    return carray(_pointer(d_words[ctx[f]]), (1, n1, n2), dtype=np.float64)


@njit(inline="always", cache=True)
def _address(ctx, i, row_bytes):
    return ctx[_ARR + 5 * i] + row_bytes


@njit(inline="always", cache=True)
def _dim(ctx, i, k):
    return ctx[_ARR + 5 * i + 1 + k]


@njit(inline="always", cache=True)
def _rows2(ctx, i, first, n):
    """Rows first .. first+n-1 of the 2-D float64 array i."""
    c = _dim(ctx, i, 1)
    return carray(_pointer(_address(ctx, i, first * c * 8)), (n, c), dtype=np.float64)


@njit(inline="always", cache=True)
def _rows3(ctx, i, first, n):
    """Rows first .. first+n-1 of the 3-D float64 array i."""
    b, c = _dim(ctx, i, 1), _dim(ctx, i, 2)
    return carray(_pointer(_address(ctx, i, first * b * c * 8)), (n, b, c), dtype=np.float64)


@njit(inline="always", cache=True)
def _whole2i(ctx, i):
    return carray(_pointer(_address(ctx, i, 0)), (_dim(ctx, i, 0), _dim(ctx, i, 1)), dtype=np.int64)


@njit(inline="always", cache=True)
def _state(d_words, ctx, f, n):
    """The first n values of mjData field f as a (1, n) float64 array, typed as the plant's own arrays are (qpos,
    qvel, ctrl, qfrc_applied), so that plant_forces has one specialisation for the callback and for Python."""
    return carray(_pointer(d_words[ctx[f]]), (1, n), dtype=np.float64)


@njit(inline="always", cache=True)
def _derived(d_words, ctx, f, n1, n2):
    """mjData field f as a read-only (1, n1, n2) float64 array, typed as the plant's read-only views of the batch's
    derived fields (site_xpos, xipos, xanchor, xaxis, xpos, xmat)."""
    return contiguous_readonly(d_words[ctx[f]], (np.int64(1), n1, n2), (n1 * n2 * 8, n2 * 8, np.int64(8)),
                               np.float64)


@njit(inline="always", cache=True)
def _derived2(d_words, ctx, f, n):
    """mjData field f as a read-only (1, n) float64 array (sensordata), typed as the plant's view of it."""
    return contiguous_readonly(d_words[ctx[f]], (np.int64(1), n), (n * 8, np.int64(8)), np.float64)


#: the plant arrays' and mjData fields' indices in the context, as the callback reads them
(i_u, i_act, i_lm, i_mp, i_mout, i_tau, i_tabs, i_hdrs, i_cidx, i_sidx, i_sprm, i_lidx, i_lprm, i_cout, i_lout, i_tmp,
 i_active, i_didx, i_dprm, i_dout, i_mtu, i_ppts, i_pstart, i_pjnt, i_pmoves, i_pfn, i_mqfrc, i_pspec, i_pprm, i_pidx,
 i_pout, i_pcount, i_ebody, i_epoint, i_eforce) = range(len(ARRAYS))
(f_qpos, f_qvel, f_ctrl, f_xfrc, f_qfrc, f_len, f_site, f_sens, f_xipos, f_xanchor, f_xaxis, f_ud, f_xpos, f_xmat,
 f_cvel, f_subtree_com) = range(_NF)


def _plant_control_template(m, d):
    """The callback's body. ``UD_OFFSET`` (the word of mjData's userdata pointer, which depends on the MuJoCo
    build) is written into the source of a generated module as a number (:func:`plant_callback`), so that numba
    can cache the compiled callback on disk like the kernels it calls."""
    ud_offset = UD_OFFSET  # noqa: F821
    words = carray(d, (_SCAN_WORDS,), dtype=np.int64)
    # userdata: [marker, context address (int64 bits), row]; a model without it has a null or short array
    ud_ptr = words[ud_offset]
    if ud_ptr == 0:
        return
    ud = carray(_pointer(ud_ptr), (N_USERDATA,), dtype=np.float64)
    if ud[0] != MARKER:
        return
    ctx_address = carray(_pointer(ud_ptr), (N_USERDATA,), dtype=np.int64)[1]
    ctx = carray(_pointer(ctx_address), (CONTEXT_LENGTH,), dtype=np.int64)
    s = np.int64(ud[2])
    nq, nv, nu, nbody, nsite, nsens, njnt, nm = ctx[_SZ], ctx[_SZ + 1], ctx[_SZ + 2], ctx[_SZ + 3], \
        ctx[_SZ + 4], ctx[_SZ + 5], ctx[_SZ + 6], ctx[_SZ + 7]
    length = _rows2(ctx, i_mtu, s, 1)
    path_start = carray(_pointer(_address(ctx, i_pstart, 0)), (_dim(ctx, i_pstart, 0),), dtype=np.int64)
    if path_start.shape[0] == 0:  # MuJoCo computed the paths: its actuator lengths
        mujoco_length = _field(words, ctx, f_len, nu, 1)
        for k in range(nm):
            length[0, k] = mujoco_length[0, k, 0]
    xfrc = _field(words, ctx, f_xfrc, nbody, 6)
    tabs = carray(_pointer(_address(ctx, i_tabs, 0)), (_dim(ctx, i_tabs, 0), _dim(ctx, i_tabs, 1),
                                                       _dim(ctx, i_tabs, 2), _dim(ctx, i_tabs, 3)),
                  dtype=np.float64)
    hdrs = carray(_pointer(_address(ctx, i_hdrs, 0)), (_dim(ctx, i_hdrs, 0), _dim(ctx, i_hdrs, 1),
                                                       _dim(ctx, i_hdrs, 2)), dtype=np.float64)
    cidx = carray(_pointer(_address(ctx, i_cidx, 0)), (_dim(ctx, i_cidx, 0),), dtype=np.int64)
    tau = carray(_pointer(_address(ctx, i_tau, 0)), (_dim(ctx, i_tau, 0),), dtype=np.float64)
    active = carray(_pointer(_address(ctx, i_active, s)), (1,), dtype=np.uint8)
    tmp = _rows2(ctx, i_tmp, s, 1)[0]
    dt = carray(_pointer(ctx_address + 8 * _FLAGS), (1,), dtype=np.float64)[0]
    # (the MuJoCo fields typed as the plant's arrays are, one specialisation of plant_forces for both; the views
    # above are the same memory)
    plant_forces(length, _rows2(ctx, i_u, s, 1), _rows2(ctx, i_act, s, 1), _rows2(ctx, i_lm, s, 1),
                 _rows2(ctx, i_mp, s * nm, nm), dt, ctx[_FLAGS + 1] != 0, tau, _rows2(ctx, i_mout, s * nm, nm),
                 ctx[_FLAGS + 2] != 0, tabs, hdrs, cidx, _derived(words, ctx, f_site, nsite, 3),
                 _derived2(words, ctx, f_sens, nsens), _derived(words, ctx, f_xipos, nbody, 3),
                 _whole2i(ctx, i_sidx), _rows2(ctx, i_sprm, 0, _dim(ctx, i_sprm, 0)), _state(words, ctx, f_qpos, nq),
                 _state(words, ctx, f_qvel, nv), _whole2i(ctx, i_lidx), _rows2(ctx, i_lprm, 0, _dim(ctx, i_lprm, 0)),
                 _state(words, ctx, f_ctrl, nm), xfrc, _state(words, ctx, f_qfrc, nv), _rows3(ctx, i_cout, s, 1),
                 _rows2(ctx, i_lout, s, 1), tmp, active, _whole2i(ctx, i_didx), _rows3(ctx, i_dprm, s, 1),
                 _derived(words, ctx, f_xanchor, njnt, 3), _derived(words, ctx, f_xaxis, njnt, 3),
                 _rows3(ctx, i_dout, s, 1), _whole2i(ctx, i_ppts), path_start,
                 _whole2i(ctx, i_pjnt), _whole2i(ctx, i_pmoves), _rows2(ctx, i_pfn, 0, _dim(ctx, i_pfn, 0)),
                 _rows2(ctx, i_mqfrc, s, 1),
                 carray(_pointer(_address(ctx, i_ebody, 0)), (_dim(ctx, i_ebody, 0),), dtype=np.int64),
                 _rows2(ctx, i_epoint, 0, _dim(ctx, i_epoint, 0)), _rows3(ctx, i_eforce, s, 1),
                 _derived(words, ctx, f_xpos, nbody, 3), _derived(words, ctx, f_xmat, nbody, 9))
    # the probes (scone_py.plant.probes): sampled after the contact, at the state being stepped
    spec = _whole2i(ctx, i_pspec)
    if spec.shape[0] > 0:
        count = carray(_pointer(_address(ctx, i_pcount, 8 * s)), (1,), dtype=np.int64)
        samples = _rows3(ctx, i_pout, s, 1)[0]
        k = count[0]
        if k < samples.shape[0]:
            index = carray(_pointer(_address(ctx, i_pidx, 0)), (_dim(ctx, i_pidx, 0),), dtype=np.int64)
            probe_values(spec, _rows2(ctx, i_pprm, 0, _dim(ctx, i_pprm, 0)), index, _rows3(ctx, i_cout, s, 1)[0],
                         _derived(words, ctx, f_xpos, nbody, 3)[0], _derived(words, ctx, f_xmat, nbody, 9)[0],
                         _derived(words, ctx, f_cvel, nbody, 6)[0], _derived(words, ctx, f_subtree_com, nbody, 3)[0],
                         samples[k])
            count[0] = k + 1


#: the names the generated callback module takes from this one
_TEMPLATE_NAMES = ("carray", "np", "N_USERDATA", "MARKER", "CONTEXT_LENGTH", "_SCAN_WORDS", "_SZ", "_FLAGS", "_pointer",
                   "_field", "_rows2", "_rows3", "_whole2i", "_address", "_dim", "_state", "_derived",
                   "_derived2") + tuple(n for n in dir() if n.startswith(("i_", "f_")))


def _callback_source(ud_offset: int) -> str:
    """The source of a module defining the compiled, disk-cached callback for a MuJoCo whose mjData holds its
    userdata pointer at word ``ud_offset``."""
    import inspect

    body = inspect.getsource(_plant_control_template)
    body = body.replace("_plant_control_template", "plant_control").replace("UD_OFFSET  # noqa: F821",
                                                                          str(int(ud_offset)))
    names = ", ".join(_TEMPLATE_NAMES)
    return (f"# generated by scone_py.plant.callback (mjData.userdata at word {ud_offset}); do not edit\n"
            "from numba import cfunc, types\n\n"
            f"from scone_py.plant.callback import {names}\n"
            "from scone_py.plant.kernels import plant_forces\n"
            "from scone_py.plant.probes import probe_values\n\n\n"
            "@cfunc(types.void(types.voidptr, types.voidptr), nopython=True, cache=True)\n" + body)


def _make_callback():
    """Compile the callback, or load it from numba's cache: its source is written once per MuJoCo struct layout into
    the numba cache folder (scone_py.core.generated) and imported from there."""
    from scone_py.core.generated import import_generated

    ud_offset = mjdata_offsets()[FIELDS.index("userdata")]
    module = import_generated("scone_py_callback", f"plant_callback_{ud_offset}", _callback_source(ud_offset))
    return module.plant_control


_compile_lock = threading.Lock()


def plant_callback():
    """The compiled ``mjcb_control`` callback: loaded from numba's disk cache, or compiled on first use (see
    :func:`_make_callback`); where :func:`compile_in_background` started a helper, its result once it ends."""
    global _callback, _helper
    with _compile_lock:  # plants made in several threads compile it once
        if _callback is None:
            if _helper is not None:
                compile_share.decline(_helper)  # a helper still waiting for a plan of kernels ends now
                _helper.wait()  # its compiled callback is then in the cache (or, where it failed, compiled here)
                _helper = None
            _callback = _make_callback()
        return _callback


_callback = None
_helper = None  #: the helper process of compile_in_background, until plant_callback has waited for it


def compile_in_background() -> bool:
    """Compile the callback into numba's disk cache in a helper process while this one compiles its other kernels
    (a fresh cache: the callback and the kernels it calls are about a quarter of the compile), so that the two run
    on two cores at once; :func:`plant_callback` waits for the helper and loads its result. The callback's
    signature does not depend on the scenario, so the helper needs nothing from this process but its environment
    (the numba cache folder). Then the helper takes its share of the control step's kernels, whose types only this
    process knows (:func:`share_compiling`, scone_py.core.compile_share), or ends when :func:`plant_callback` is
    called first. Nothing is started on one core, or where the callback is already loaded; returns whether a helper
    was started."""
    import os
    import subprocess
    import sys

    global _helper
    with _compile_lock:
        if _callback is not None or _helper is not None or available_cores() < 2:
            return False
        try:
            # the callback, then its share of the kernels this process hands it (share_compiling)
            code = ("from scone_py.plant.callback import plant_callback; plant_callback(); "
                    f"from scone_py.core.compile_share import follow; follow({os.getpid()})")
            _helper = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.DEVNULL,
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        except OSError:
            return False
    return True


def helper_running() -> bool:
    """Whether a helper of :func:`compile_in_background` may still take a share of this process's compiling."""
    return _helper is not None and _helper.poll() is None


def share_compiling(units: list) -> bool:
    """Compile these units (scone_py.core.compile_share) together with the helper of :func:`compile_in_background`,
    where one runs: it takes them from the back of the list while this process takes them from the front. Returns
    whether a helper shared them; either way the caller then loads each as usual (from numba's cache)."""
    global _helper
    with _compile_lock:
        if _helper is None:
            return False
        shared = compile_share.share(_helper, units)
        _helper = None  # it has ended (or had ended before)
        return shared


_install_lock = threading.Lock()
_installed_count = 0


class installed:
    """Context manager: the plant callback is MuJoCo's ``mjcb_control`` inside the block, and nothing outside it.
    MuJoCo's callback is one for the process: plants stepping in several threads share the installation, which is
    removed when the last of them leaves."""

    def __enter__(self):
        global _installed_count
        callback = _callback if _callback is not None else plant_callback()
        with _install_lock:
            if _installed_count == 0:
                mujoco.set_mjcb_control(callback.ctypes)
                _set_quiet_clock(True)
            _installed_count += 1
        return self

    def __exit__(self, *exc):
        global _installed_count
        with _install_lock:
            _installed_count -= 1
            if _installed_count == 0:
                mujoco.set_mjcb_control(None)
                _set_quiet_clock(False)
        return False


_clock_set = False  #: whether installed set MuJoCo's clock (and so removes it)


def _set_quiet_clock(on: bool) -> None:
    """MuJoCo's profiler clock reads 0 while plants step (scone_py.plant.clock), where the user has set none."""
    global _clock_set
    if on:
        if mujoco.get_mjcb_time() is None:
            from scone_py.plant.clock import zero_clock

            mujoco.set_mjcb_time(zero_clock.ctypes)
            _clock_set = True
    elif _clock_set:
        mujoco.set_mjcb_time(None)
        _clock_set = False
