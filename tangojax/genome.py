"""Genome files: `champion.npz` with a `genes` array (body genes ++ controller genes) + metadata."""

from __future__ import annotations

import dataclasses
import os
import re
import tempfile

import numpy as np

from tangojax import body, controller, limits, sim

_ASSIGN = re.compile(r"^\s*([a-z_]+)(?:\[(\w+)\])?\s*=\s*(\S+)\s*$")
# tau and gain have one gene per evolved neuron, in controller.EVOLVED order: gene tau[6] is AV,
# whose neuron index (controller.AV) is 7. Naming the neuron, tau[AV], avoids that off-by-one.
PER_NEURON = ("tau", "gain")
EVOLVED_NAMES = tuple(controller.NEURON_NAMES[n] for n in controller.EVOLVED)
WIRING_KEYS = tuple(f.name for f in dataclasses.fields(controller.Wiring))  # eval_<key> in .npz
# what `walk_settings` reads (and lets override)
WALK_KEYS = (*WIRING_KEYS, "max_flight_s", "push_point", "push_max_n")


def handset() -> np.ndarray:
    """The documented hand-set genome: nominal body ++ `controller.handset()`."""
    return np.concatenate([body.nominal_genes(), controller.handset()]).astype(np.float32)


def load(spec: str) -> tuple[np.ndarray, dict]:
    """Genes and metadata from a `.npz` path, or the hand-set genome for "handset".

    Raises ValueError with a one-line reason for a missing file, a file without a `genes` array,
    a wrong length, or values outside [0, 1].
    """
    if spec == "handset":
        return handset(), {"source": "handset"}
    if not os.path.isfile(spec):
        raise ValueError(f"no such genome file: {spec}")
    try:
        with np.load(spec, allow_pickle=False) as z:
            if "genes" not in z:
                raise ValueError(f"{spec} has no 'genes' array")
            genes = np.asarray(z["genes"], np.float32)
            meta = {k: z[k].item() if z[k].ndim == 0 else z[k].tolist() for k in z.files
                    if k != "genes"}  # fmt: skip
    except ValueError:
        raise
    except Exception as exc:  # a truncated or non-npz file
        why = type(exc).__name__
        raise ValueError(f"{spec} is not a readable .npz genome file ({why})") from exc
    if genes.shape != (sim.NUM_GENES,):
        raise ValueError(f"{spec}: 'genes' has shape {genes.shape}, expected ({sim.NUM_GENES},)")
    if not np.all(np.isfinite(genes)) or genes.min() < 0 or genes.max() > 1:
        raise ValueError(f"{spec}: genes must be finite and in [0, 1]")
    return genes, meta


def save(path: str, genes, **meta) -> None:
    """Write `genes` + scalar metadata atomically (temp file, then rename)."""
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=d, suffix=".npz")
    os.close(fd)
    extra = {k: np.asarray(v) for k, v in meta.items()}
    np.savez(tmp, genes=np.asarray(genes, np.float32), **extra)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would hide a shared champion from others
    os.replace(tmp, path)


def wiring(meta: dict, **overrides) -> controller.Wiring:
    """The controller wiring a genome was evolved with, from its champion.npz metadata
    (`eval_knee_pressure`, `eval_knee_extend_rad_s`); the paper's where none is recorded.
    `overrides` (knee_pressure=…, knee_extend_rad_s=…; None = keep) take precedence."""
    base = controller.PAPER
    kw = {k: meta.get(f"eval_{k}", getattr(base, k)) for k in WIRING_KEYS}
    kw.update({k: v for k, v in overrides.items() if v is not None and k in WIRING_KEYS})
    w = controller.Wiring(**{k: type(getattr(base, k))(v) for k, v in kw.items()})
    w.validate()
    return w


def hop_limit_s(meta: dict, override: float | None = None) -> float:
    """The flight limit (s) a genome was evolved with (`eval_max_flight_s`; inf = none)."""
    if override is not None:
        return float(override)
    return float(meta.get("eval_max_flight_s", float("inf")))


def walk_settings(meta: dict, **overrides) -> dict:
    """`sim.SimConfig` keyword arguments (wiring, max_flight_s, push_point, push_max_n) a genome
    was evolved with, from its metadata; a non-None override (a `WALK_KEYS` name) replaces the
    recorded value. ValueError if invalid."""
    unknown = set(overrides) - set(WALK_KEYS)
    if unknown:
        raise ValueError(f"unknown walk setting(s) {', '.join(sorted(unknown))}")
    push_point = overrides.get("push_point") or str(meta.get("eval_push_point", "com"))
    limits.check_push_point(push_point)
    push_max_n = overrides.get("push_max_n")
    if push_max_n is None:
        push_max_n = meta.get("eval_push_max_n", limits.PUSH_MAX_LEGACY_N)
    limits.check_push_max_n(float(push_max_n))
    return {
        "wiring": wiring(meta, **overrides),
        "max_flight_s": hop_limit_s(meta, overrides.get("max_flight_s")),
        "push_point": push_point,
        "push_max_n": float(push_max_n),
    }


def describe(settings: dict) -> str:
    """One line for `walk_settings(...)`: knee wiring and hop limit."""
    w = settings["wiring"]
    extra = f", push-off dead zone ±{w.push_off_deadzone:g}" if w.push_off_deadzone else ""
    if w.ankle_torque_nm != controller.PAPER.ankle_torque_nm:
        extra += f", ankle torque {w.ankle_torque_nm:g} N·m"
    if w.hip_torque_nm != controller.PAPER.hip_torque_nm:
        extra += f", hip torque {w.hip_torque_nm:g} N·m"
    if settings.get("push_point", "com") != "com":
        extra += f", push at the {settings['push_point']}"
    if settings.get("push_max_n", sim.SimConfig.push_max_n) != sim.SimConfig.push_max_n:
        extra += f", push cap {settings['push_max_n']:g} N"
    return (f"knee pressure {w.knee_pressure}, knee extension {w.knee_extend_rad_s:g} rad/s"
            f"{extra}, hop limit {settings['max_flight_s']:g} s")  # fmt: skip


def gene_slots() -> dict:
    """field name -> (first gene index in the genome, size, lo, hi, log)."""
    slots = {row[0]: (i, 1, row[1], row[2], False) for i, row in enumerate(body.GENE_TABLE)}
    i = body.NUM_GENES
    for name, size, lo, hi, log, _ in controller.GENE_TABLE:
        slots[name] = (i, size, lo, hi, log)
        i += size
    return slots


def gene_names() -> list[str]:
    """One name per gene, in genome order: a field, `field[i]` for an entry of a vector field, or
    `tau[NEURON]` / `gain[NEURON]` (e.g. `gain[AV]`) for the per-neuron fields."""
    names = []
    for name, (_, size, *_rest) in gene_slots().items():
        if name in PER_NEURON:
            names += [f"{name}[{n}]" for n in EVOLVED_NAMES]
        else:
            names += [f"{name}[{i}]" for i in range(size)] if size > 1 else [name]
    return names


def _entry(name: str, idx: str, size: int) -> int:
    """The entry `idx` of field `name`: a position (0-based), or a neuron name for tau/gain."""
    if idx.isdigit():
        if int(idx) >= size:
            raise ValueError(f"{name} has {size} entries, index {idx} is out of range")
        return int(idx)
    if name in PER_NEURON and idx.upper() in EVOLVED_NAMES:
        return EVOLVED_NAMES.index(idx.upper())
    if name in PER_NEURON:
        raise ValueError(f"{name}[{idx}]: {idx} is not an evolved neuron "
                         f"({', '.join(EVOLVED_NAMES)})")  # fmt: skip
    raise ValueError(f"{name}[{idx}]: the index must be a number below {size}")


def physical_value(genes, index: int) -> float:
    """Gene `index` of `genes` in the units of its GENE_TABLE row (the inverse of `apply_set`)."""
    for start, size, lo, hi, log in gene_slots().values():
        if start <= index < start + size:
            return float(controller.gene_to_value(float(genes[index]), lo, hi, log))
    raise IndexError(f"gene index {index} is outside 0..{sim.NUM_GENES - 1}")


def apply_set(genes, text: str) -> np.ndarray:
    """A copy of `genes` with physical values assigned, e.g. "w_knee[1]=-1, gain[AV]=2, tau=2"
    (units of the GENE_TABLEs; an index, or a neuron name for tau and gain, picks one entry,
    none the whole field); ValueError names the fault."""
    slots = gene_slots()
    out = np.array(genes, np.float64)
    for part in text.split(","):
        m = _ASSIGN.match(part)
        if not m:
            raise ValueError(f"{part!r} is not NAME=VALUE or NAME[i]=VALUE")
        name, idx, value = m.group(1), m.group(2), m.group(3)
        if name not in slots:
            raise ValueError(f"unknown gene field {name!r} (fields: {', '.join(slots)})")
        start, size, lo, hi, log = slots[name]
        try:
            v = float(value)
        except ValueError:
            raise ValueError(f"{value!r} is not a number") from None
        if not min(lo, hi) <= v <= max(lo, hi):
            raise ValueError(f"{name}={v:g} is outside its range [{lo:g}, {hi:g}]")
        g = controller.value_to_gene(v, lo, hi, log)
        sel = slice(start, start + size) if idx is None else start + _entry(name, idx, size)
        out[sel] = g
    return out.astype(np.float32)
