"""``ldvkit init FOLDER``: write ``shots.csv`` and an ``experiment.toml`` template for a folder of scope files.

The particle and repetition of each shot come from its file name: ``--pattern`` names them with the
placeholders ``{particle}``, ``{repetition}`` and, for instruments that write one file per channel
(Tektronix TDS ``F0000CH1.CSV`` + ``F0000CH2.CSV``), ``{channel}``; ``*`` matches anything within one
path component.  Placeholders may come in any order, numbers may be zero-padded (``p007`` is 7),
and matching ignores case.  The pattern is matched against the end of each file's path below FOLDER
without its extension (``p{particle}_r{repetition}`` matches ``p01_r2.csv``, ``day2/P01_R2.CSV.gz``;
``p{particle}_r{repetition}/F*CH{channel}`` matches TDS saves in one folder per shot).  Without
``--pattern`` the numbers are found in the names (:func:`detect_pattern`) and the pattern used is
printed.

Each matched file is opened with ldvkit's readers: a file holding several records (segments,
FastFrame, sequence) is listed as ``file#1`` .. ``file#k`` (its records are then the repetitions, so
the pattern must not also give ``{repetition}``); the channels and units found go into the template
as comments, with the LDV and trigger channel guesses said as guesses.  Byte-identical copies (a
``backup/`` folder, ``... - Copy.csv``) are listed once, the original kept (the rule of
:func:`ldvkit.io.folder.collapse_copies`).  Nothing is overwritten: an existing ``shots.csv`` or
``experiment.toml`` is an error naming it (exit 1); both files are written atomically, and only when
both can be.
"""
from __future__ import annotations

import csv
import io
import os
import re
import sys
import tempfile
from collections import Counter
from pathlib import Path

from .. import defaults as _d
from .._files import default_permissions
from ..experiment import parse_experiment

__all__ = ["add_parser", "run", "compile_pattern", "detect_pattern", "plan_folder", "manifest_text",
           "experiment_template", "DATA_SUFFIXES"]

#: Extensions (lower case, ``.gz`` stripped) of files taken as instrument data; files with other
#: extensions (notes, pictures, ``.json``, scope setup files) are never listed.
DATA_SUFFIXES = (".csv", ".tsv", ".dat", ".lvm", ".tdms", ".wfm", ".bin", ".isf", ".trc", ".uff", ".unv", ".mat")
_PLACEHOLDERS = ("particle", "repetition", "channel")
_KEYWORDS = {
    "particle": ("p", "part", "particle", "bead", "b", "pos", "position", "point", "pt", "sphere", "ball"),
    "repetition": ("r", "rep", "repetition", "rpt", "s", "shot", "run", "t", "trial", "take", "try", "m", "meas"),
    "channel": ("ch", "chan", "channel", "c"),
}


def add_parser(subparsers):
    """Register ``init`` and its options (imports nothing heavy)."""
    p = subparsers.add_parser(
        "init", help="write shots.csv and an experiment.toml template for a folder of scope files",
        description="List the shot files of FOLDER in a new FOLDER/shots.csv (particle and repetition from the "
                    "file names) and write a commented FOLDER/experiment.toml template with the channels and units "
                    "found in the files. Never overwrites a file. Then edit experiment.toml and run "
                    "`ldvkit report FOLDER -o OUT`.")
    p.add_argument("folder", metavar="FOLDER", help="folder of scope files (any layout below it)")
    p.add_argument("--pattern", default=None,
                   help="file name pattern, e.g. 'p{particle}_r{repetition}' or "
                        "'shot{repetition}_bead{particle}_CH{channel}'; '*' matches anything (default: found "
                        "from the numbers in the names)")
    p.add_argument("--channels", default=None, metavar="LDV,TRIGGER",
                   help="with one file per channel: the {channel} values of the LDV and the trigger file "
                        "(default: the first two in natural order, LDV first)")
    p.add_argument("--case", default="R1",
                   help="paper chain written into the [chain] template: AR1, R1, AR2 or R2 (default R1); edit it")
    p.add_argument("--skip-unmatched", action="store_true",
                   help="leave data files the pattern does not match out of shots.csv instead of stopping")
    p.add_argument("--manifest-only", action="store_true",
                   help="write only shots.csv (keep the experiment.toml that is there)")
    p.add_argument("-q", "--quiet", action="store_true", help="no summary lines")
    return p


# ---------------------------------------------------------------------------------------------------
# patterns
# ---------------------------------------------------------------------------------------------------
def compile_pattern(pattern: str) -> re.Pattern:
    """The regular expression of a file name pattern.

    Parameters
    ----------
    pattern : str
        Text with ``{particle}`` (required), ``{repetition}`` and ``{channel}`` (each at most once)
        and ``*`` (any characters but ``/``); the rest is literal.

    Returns
    -------
    re.Pattern
        Case-insensitive; groups ``particle``, ``repetition`` (digits) and ``channel``; anchored at
        the end and at a ``/`` or the start (use ``.search`` on the path without its extension).

    Raises
    ------
    ValueError
        An unknown or repeated placeholder, or no ``{particle}``.

    Examples
    --------
    >>> rx = compile_pattern("F*CH{channel}_p{particle}")
    >>> m = rx.search("run2/f0003ch1_P07")
    >>> m["particle"], m["channel"]
    ('07', '1')
    """
    out, seen = [], set()
    for tok in re.split(r"(\{[^{}]*\}|\*)", pattern):
        if tok == "*":
            out.append(r"[^/]*?")
        elif tok.startswith("{") and tok.endswith("}"):
            name = tok[1:-1].strip()
            if name not in _PLACEHOLDERS:
                raise ValueError(f"--pattern {pattern!r}: unknown placeholder {tok}; use {{particle}}, "
                                 "{repetition} and (one file per channel) {channel}")
            if name in seen:
                raise ValueError(f"--pattern {pattern!r}: {tok} given twice")
            seen.add(name)
            out.append(rf"(?P<{name}>\d+)" if name != "channel" else r"(?P<channel>[^/]+?)")
        elif tok:
            if "{" in tok or "}" in tok:
                raise ValueError(f"--pattern {pattern!r}: unbalanced brace in {tok!r}")
            out.append(re.escape(tok))
    if "particle" not in seen:
        raise ValueError(f"--pattern {pattern!r} has no {{particle}}; e.g. 'p{{particle}}_r{{repetition}}'")
    return re.compile(r"(?:^|/)" + "".join(out) + r"$", re.IGNORECASE)


def _stem(rel: str) -> str:
    """A relative path without its extension (``.gz`` and one more)."""
    s = rel[:-3] if rel.lower().endswith(".gz") else rel
    head, _, name = s.rpartition("/")
    if "." in name.lstrip("."):
        name = name[:name.rfind(".")]
    return f"{head}/{name}" if head else name


def _match(rx, rel):
    """The match of `rx` on the path without extension, else on the whole path (a pattern with the extension)."""
    return rx.search(_stem(rel)) or rx.search(rel)


def _prefix_word(text: str) -> str:
    m = re.search(r"([A-Za-z]+)[\s_\-.]*$", text)
    return m.group(1).lower() if m else ""


def _pattern_of(names: list[str]) -> tuple[str | None, str]:
    """A pattern for names that share one template (digits replaced), or (None, why)."""
    split = [re.split(r"(\d+)", n) for n in names]
    texts, digits = split[0][0::2], [s[1::2] for s in split]
    if any(ch in "".join(texts) for ch in "{}*"):
        return None, "the names hold '{', '}' or '*'"
    n = len(digits[0])
    roles = [None] * n
    for i in range(n):
        vals = [d[i] for d in digits]
        if len(set(vals)) == 1:
            roles[i] = "literal"
        elif len({int(v) for v in vals}) == 1:
            roles[i] = "*"
    for i in range(n):
        if roles[i] is None:
            word = _prefix_word(texts[i])
            for role, words in _KEYWORDS.items():
                if word in words and role not in roles:
                    roles[i] = role
                    break
    free = [i for i in range(n) if roles[i] is None]
    want = [r for r in ("particle", "repetition") if r not in roles]
    if len(free) > len(want):
        if want == ["particle", "repetition"] and len(free) >= 2:
            return None, (f"{len(free)} numbers vary in the names and none is marked like a particle (p01) or "
                          "repetition (r1)")
        for i in free[len(want):]:
            roles[i] = "*"            # e.g. a scope's running file number next to p01_r1
        free = free[:len(want)]
    for i, role in zip(free, want):
        roles[i] = role
    if "particle" not in roles:
        return None, "no number in the names can be the particle"
    if "repetition" not in roles and roles.index("particle") in free:
        return None, "only one number changes and no word marks it (a running file number?)"
    out = []
    for i, text in enumerate(texts):
        out.append(text)
        if i < n:
            out.append(digits[0][i] if roles[i] == "literal" else "*" if roles[i] == "*" else "{" + roles[i] + "}")
    return "".join(out), ""


def detect_pattern(files: list[str]) -> tuple[str, str]:
    """Find the pattern of the shot file names: ``(pattern, how)``.

    The names (without extension) of the most common template (the name with every number replaced)
    are compared: a number that never changes is literal; a changing one is ``{channel}``,
    ``{particle}`` or ``{repetition}`` by the word before it (``ch``, ``p``/``bead``/``pos``,
    ``r``/``rep``/``shot``/``run``/``trial``), else the first unmarked changing number is the
    particle and the second the repetition (a guess, said in `how`); further changing numbers
    (a scope's running file number) match anything.  When the file names alone do not tell, the
    folder name is taken with them (TDS saves: ``p01_r1/F0000CH1.CSV``).

    Raises
    ------
    ValueError
        Saying why no pattern could be found, with an example name and the ``--pattern`` to give.
    """
    why, found = "no files", []
    for depth in (1, 2):
        names = ["/".join(_stem(f).split("/")[-depth:]) for f in files]
        if depth == 2 and all("/" not in n for n in names):
            break
        templates = Counter(re.sub(r"\d+", "#", n) for n in names)
        if not templates:
            break
        best = templates.most_common(1)[0][0]
        same = [n for n in names if re.sub(r"\d+", "#", n) == best]
        pat, why_here = _pattern_of(same)
        if pat is None:
            why = why_here if depth == 1 else why
            continue
        placed = re.findall(r"([^{}]*)\{(\w+)\}", pat)
        n_marked = sum(_prefix_word(t) in _KEYWORDS.get(r, ()) for t, r in placed)
        # the better pattern: one with a repetition, then more numbers marked by a word; ties: the file name
        found.append(((("{repetition}" in pat), n_marked, -depth), pat, n_marked == len(placed)))
    if found:
        _, pat, marked = max(found)
        how = "detected from the names" + ("" if marked else
                                           " (unmarked numbers: the first taken as the particle, the next as "
                                           "the repetition; give --pattern if that is wrong)")
        return pat, how
    example = files[0] if files else "(none)"
    raise ValueError(f"cannot tell particle and repetition from the file names ({why}; e.g. {example!r}); "
                     "give --pattern, e.g. --pattern 'p{particle}_r{repetition}'")


# ---------------------------------------------------------------------------------------------------
# the folder
# ---------------------------------------------------------------------------------------------------
def _natural(s: str):
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", s)]


def _data_files(folder: Path) -> tuple[list[str], list[str]]:
    """(data files, other files) below `folder`, relative posix paths, sorted; hidden files and
    ldvkit's own files left out."""
    from ..io.folder import EXPERIMENT, MANIFEST     # lazy: io loads when the command runs, not at start-up
    data, other = [], []
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        if not p.is_file() or any(part.startswith(".") for part in rel.split("/")) or rel in (EXPERIMENT, MANIFEST):
            continue
        name = rel.lower()[:-3] if rel.lower().endswith(".gz") else rel.lower()
        (data if name.endswith(DATA_SUFFIXES) else other).append(rel)
    return data, other


def plan_folder(folder, pattern: str | None = None, channels: str | None = None,
                skip_unmatched: bool = False) -> dict:
    """What ``ldvkit init`` would write for `folder` (reads the files, writes nothing).

    Parameters
    ----------
    folder : str or Path
    pattern : str, optional
        See :func:`compile_pattern`; default :func:`detect_pattern`.
    channels : str, optional
        ``"LDV,TRIGGER"``: the ``{channel}`` values of the LDV and trigger files.
    skip_unmatched : bool
        Leave unmatched data files out instead of raising.

    Returns
    -------
    dict
        ``rows`` (``[(file cell, particle, repetition)]`` sorted), ``pattern``, ``how``,
        ``unmatched``, ``copies`` (``[(kept, dropped)]``), ``unreadable`` (``{file: reason}``),
        ``info`` (``{file: {format, channels, units, n_records, n_samples, dt}}`` of the files read),
        ``ldv_channel``, ``trigger_channel`` (the guesses), ``per_channel`` (``(ldv value, trigger
        value)`` or None), ``other_channels`` (files of a third channel, not listed), ``other`` (files
        that are not data).

    Raises
    ------
    ValueError
        No data file; no pattern; data files that match nothing (listed); two files for one shot;
        a multi-record file with ``{repetition}``; a shot missing its LDV or trigger file.
    """
    from ..io import read_records     # lazy: io loads when the command runs, not at start-up
    from ..io.folder import _original_rank, identical_groups     # lazy: io loads when the command runs, not at start-up

    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: not a folder")
    data, other = _data_files(folder)
    if not data:
        raise ValueError(f"{folder}: no data files ({', '.join(DATA_SUFFIXES)}, optionally .gz) below it")
    # byte-identical copies: one of each group is listed (the original), whatever the names say
    copies = []
    for g in identical_groups(folder, data):
        keep = min(g, key=_original_rank)
        copies += [(keep, f) for f in g if f != keep]
    dropped = {d for _, d in copies}
    data = [f for f in data if f not in dropped]
    how = "given"
    if pattern is None:
        pattern, how = detect_pattern(data)
    rx = compile_pattern(pattern)
    matched, unmatched = {}, []
    for f in data:
        m = _match(rx, f)
        if m is None:
            unmatched.append(f)
        else:
            matched[f] = m.groupdict()
    if not matched:
        raise ValueError(f"{folder}: no file matches the pattern {pattern!r} ({len(unmatched)} data files, e.g. "
                         f"{unmatched[0]!r}); give --pattern")
    if unmatched and not skip_unmatched:
        shown = ", ".join(unmatched[:10]) + (f" and {len(unmatched) - 10} more" if len(unmatched) > 10 else "")
        raise ValueError(f"{len(unmatched)} data file(s) match nothing of the pattern {pattern!r}: {shown}; give "
                         "--pattern, move them out of the folder, or --skip-unmatched to leave them out")
    has_rep = "(?P<repetition>" in rx.pattern
    per_channel = None
    if "(?P<channel>" in rx.pattern:
        values = sorted({g["channel"] for g in matched.values()}, key=_natural)
        if channels is not None:
            want = [c.strip() for c in channels.split(",")]
            if len(want) != 2 or not all(want):
                raise ValueError(f"--channels {channels!r}: expected two channel values, LDV first, e.g. '1,2'")
            low = {v.lower(): v for v in values}
            bad = [c for c in want if c.lower() not in low]
            if bad:
                raise ValueError(f"--channels {channels!r}: {bad} not among the {{channel}} values found {values}")
            per_channel = tuple(low[c.lower()] for c in want)
        elif len(values) < 2:
            raise ValueError(f"pattern {pattern!r}: every file has {{channel}} {values}; one file per channel needs "
                             "an LDV and a trigger file per shot")
        else:
            per_channel = (values[0], values[1])
    # group the files into shots
    shots: dict = {}
    other_channels = []
    for f, g in matched.items():
        key = (int(g["particle"]), int(g["repetition"]) if has_rep else None)
        if per_channel is not None:
            ch = next((c for c in per_channel if c.lower() == g["channel"].lower()), None)
            if ch is None:
                other_channels.append(f)        # a third channel: not listed
                continue
            slot = shots.setdefault(key, {})
            if ch in slot:
                raise ValueError(f"{slot[ch]} and {f} are both particle {key[0]}"
                                 + (f" repetition {key[1]}" if has_rep else "") + f" channel {ch} (and differ)")
            slot[ch] = f
        else:
            if key in shots:
                raise ValueError(f"{shots[key]} and {f} are both particle {key[0]}"
                                 + (f" repetition {key[1]}" if has_rep else "")
                                 + f" (and differ); check --pattern {pattern!r}")
            shots[key] = f
    if per_channel is not None:
        incomplete = [(k, s) for k, s in shots.items() if len(s) < 2]
        if incomplete:
            (k, s), = incomplete[:1]
            have = next(iter(s.values()))
            lack = [c for c in per_channel if c not in s][0]
            raise ValueError(f"{len(incomplete)} shot(s) lack a channel file, e.g. particle {k[0]}"
                             + (f" repetition {k[1]}" if has_rep else "") + f": no channel {lack!r} file beside {have}")
        shots = {k: [s[per_channel[0]], s[per_channel[1]]] for k, s in shots.items()}
    else:
        shots = {k: [f] for k, f in shots.items()}
    # open every file: records, channels, units
    info, unreadable = {}, {}
    for parts in shots.values():
        for f in parts:
            try:
                recs = read_records(folder / f)
            except (ValueError, OSError) as e:
                unreadable[f] = str(e)
                continue
            r0 = recs[0]
            info[f] = {"format": r0.meta.format, "channels": list(r0.channels),
                       "units": [r0.units[c] for c in r0.channels], "n_records": len(recs),
                       "n_samples": r0.n_samples, "dt": r0.sample_interval,
                       "roles": (r0.meta.ldv_channel, r0.meta.trigger_channel)}
    rows = []
    for (particle, rep), parts in shots.items():
        ks = {info[f]["n_records"] for f in parts if f in info}
        k = max(ks) if ks else 1
        if len(ks) > 1:
            raise ValueError(f"{' + '.join(parts)}: the channel files hold {sorted(ks)} records; expected the same")
        if k == 1:
            rows.append(("+".join(parts), particle, rep if has_rep else 1))
        elif has_rep:
            raise ValueError(f"{parts[0]} holds {k} records (one shot each), and the pattern {pattern!r} gives a "
                             "{repetition} too; use a pattern without {repetition}: the records become "
                             f"repetitions 1..{k}")
        else:
            rows += [("+".join(f"{p}#{j}" for p in parts), particle, j) for j in range(1, k + 1)]
    rows.sort(key=lambda r: (r[1], r[2], _natural(r[0])))
    seen = {}
    for cell, particle, rep in rows:
        if (particle, rep) in seen:
            raise ValueError(f"{seen[(particle, rep)]} and {cell} are both particle {particle} repetition {rep}; "
                             f"check --pattern {pattern!r}")
        seen[(particle, rep)] = cell
    ldv, trig = _guess_channels(info, per_channel, shots)
    return {"rows": rows, "pattern": pattern, "how": how, "unmatched": unmatched, "copies": copies,
            "unreadable": unreadable, "info": info, "ldv_channel": ldv, "trigger_channel": trig,
            "per_channel": per_channel, "other_channels": other_channels, "other": other}


def _guess_channels(info, per_channel, shots):
    """(LDV, trigger) channel names for experiment.toml: by role for native files, the channel of each
    per-channel file, else the first two channels of the files (a guess)."""
    if not info:
        return _d.LDV_CHANNEL, _d.TRIGGER_CHANNEL
    if per_channel is not None:
        first = next(iter(shots.values()))
        chans = [info.get(f, {}).get("channels") or [None] for f in first]
        return (chans[0][0] or _d.LDV_CHANNEL), (chans[1][0] or _d.TRIGGER_CHANNEL)
    common = Counter(tuple(i["channels"]) for i in info.values()).most_common(1)[0][0]
    roles = next(iter(info.values()))["roles"]
    if all(roles) and roles[0] in common and roles[1] in common:
        return roles
    if _d.LDV_CHANNEL in common and _d.TRIGGER_CHANNEL in common:
        return _d.LDV_CHANNEL, _d.TRIGGER_CHANNEL
    if len(common) >= 2:
        return common[0], common[1]
    return (common[0] if common else _d.LDV_CHANNEL), _d.TRIGGER_CHANNEL


# ---------------------------------------------------------------------------------------------------
# the two files
# ---------------------------------------------------------------------------------------------------
def manifest_text(rows) -> str:
    """``shots.csv`` text: ``file,particle,repetition,striker_velocity_m_s,notes,exclude`` (the last
    three empty, to be filled in)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["file", "particle", "repetition", "striker_velocity_m_s", "notes", "exclude"])
    for cell, particle, rep in rows:
        w.writerow([cell, particle, rep, "", "", ""])
    return buf.getvalue()


def _toml_str(s) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def experiment_template(plan: dict, case: str = "R1") -> str:
    """A commented ``experiment.toml`` for `plan` (:func:`plan_folder`): the paper chain `case`, the
    defaults of :mod:`ldvkit.defaults`, and the channels found (guesses marked as such)."""
    import sim     # lazy: the CLI's start-up loads no sim (tests/test_import_contracts.py)

    key = str(case).upper()
    if key not in sim.PAPER_CASES:
        raise ValueError(f"--case {case!r}: unknown; use one of {', '.join(sim.PAPER_CASES)}")
    heavy, light, _, n_case = sim.PAPER_CASES[key]
    rows = plan["rows"]
    top = max(r[1] for r in rows)
    n_beads = max(int(n_case), top)
    info = plan["info"]
    found = Counter((i["format"], tuple(f"{c} [{u}]" for c, u in zip(i["channels"], i["units"])))
                    for i in info.values())
    lines = ["# experiment.toml written by `ldvkit init`: a TEMPLATE. Check every value against your setup;",
             "# lines marked EDIT or GUESS need your eyes. The full schema is in docs/DESIGN.md.",
             f"# {len(rows)} shot(s) over particles {min(r[1] for r in rows)}..{top} in shots.csv "
             f"(pattern {plan['pattern']!r}).",
             "# Files found (reader format: channels [units]):"]
    for (fmt, chans), n in found.most_common(6):
        lines.append(f"#   {fmt}: {', '.join(chans)}  ({n} file{'s' if n > 1 else ''})")
    if info:
        dts = sorted({round(i["dt"], 15) for i in info.values() if i["dt"] == i["dt"]})
        ns = sorted({i["n_samples"] for i in info.values()})
        lines.append(f"#   records of {ns[0]}{'..' + str(ns[-1]) if len(ns) > 1 else ''} samples, "
                     f"interval {', '.join(f'{d:.6g}' for d in dts[:3])} s")
    if plan["unreadable"]:
        lines.append(f"#   {len(plan['unreadable'])} file(s) could not be read (listed anyway; the report "
                     "says why), e.g. " + next(iter(plan["unreadable"])))
    pc = plan["per_channel"]
    ldv, trig = plan["ldv_channel"], plan["trigger_channel"]
    roles = next(iter(info.values()))["roles"] if info else (None, None)
    native = pc is None and all(roles) and (ldv, trig) == tuple(roles)
    if pc is not None:
        ldv_note = (f"from the {pc[0]!r} files (first in each shots.csv '+' cell); GUESS: {{channel}} {pc[0]!r} "
                    f"is the LDV, {pc[1]!r} the trigger (ldvkit init --channels to swap)")
        trig_note = f"the piezo sensor bead (bead 1), from the {pc[1]!r} files (second in each '+' cell)"
    elif native:
        ldv_note, trig_note = "native ldvkit files: the LDV column", "native ldvkit files: the trigger column"
    else:
        ldv_note = "GUESS: the first channel of the files; swap with [trigger] if the LDV is on another"
        trig_note = "the piezo sensor bead (bead 1); GUESS: the second channel"

    def c(text, comment=""):
        return f"{text:<30}# {comment}" if comment else text

    lines += ["",
              "[chain]",
              f"# EDIT: the paper's {key} chain as a starting point (ldvkit init --case AR1, R1, AR2, R2).",
              c(f'material = "{_d.MATERIAL}"', "or E_Pa, nu, rho_kg_m3"),
              c(f"heavy_diameter_mm = {heavy!r}"),
              c(f"light_diameter_mm = {light!r}"),
              c(f"n_beads = {n_beads}", "alternating, heavy first; or diameters_mm = [...]"
                + ("" if n_beads == n_case else f"; raised from {n_case} to the highest particle found")),
              c(f"wall = {'true' if _d.WALL else 'false'}", "a rigid wall after the last bead (default)"),
              c("# sensor_mass_g = 28.4", "bead 1's measured mass, when a piezo is embedded in it"),
              "",
              "[striker]",
              c(f"diameter_mm = {heavy!r}", "EDIT: the striker bead"),
              c(f"velocity_m_s = {_d.V0_M_S!r}", "nominal impact velocity, m/s (default); per shot: shots.csv "
                                                 "striker_velocity_m_s"),
              "",
              "[ldv]",
              c(f"angle_deg = {_d.ANGLE_DEG!r}", "EDIT: beam angle to the chain axis, degrees (default)"),
              c(f"scale_m_s_per_V = {_d.SCALE_M_S_PER_V!r}", "EDIT: decoder sensitivity, (m/s)/V (default; "
                                                             "a decoder range in mm/s per V is / 1000)"),
              c(f"channel = {_toml_str(ldv)}", ldv_note),
              c(f"delay_s = {_d.DELAY_S!r}", "decoder group delay, s, removed before alignment (default)"),
              "",
              "[trigger]",
              c(f"channel = {_toml_str(trig)}", trig_note),
              c(f"polarity = {_d.TRIGGER_POLARITY}", "+1 if compression gives a positive voltage (default), -1 "
                                                    "if negative"),
              ""]
    return "\n".join(lines)


def _write_new(path: Path, text: str) -> None:
    """Write `path` atomically without ever replacing a file: a temporary sibling is hard-linked into
    place (which fails when `path` exists), then removed."""
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        default_permissions(tmp)
        try:
            os.link(tmp, path)
        except FileExistsError:
            raise FileExistsError(f"{path} exists; ldvkit init never overwrites a file (remove or rename it)") from None
        except OSError:                         # no hard links on this file system
            if path.exists():
                raise FileExistsError(f"{path} exists; ldvkit init never overwrites a file") from None
            os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def run(args) -> int:
    """Plan the folder, refuse existing files, write shots.csv and experiment.toml; exit code 0."""
    from ..io.folder import EXPERIMENT, MANIFEST     # lazy: io loads when the command runs, not at start-up

    folder = Path(args.folder)
    targets = [folder / MANIFEST] + ([] if args.manifest_only else [folder / EXPERIMENT])
    exist = [str(p) for p in targets if p.exists()]
    if exist:
        hint = "" if args.manifest_only or (folder / MANIFEST).exists() else \
            " (--manifest-only writes shots.csv alone and keeps experiment.toml)"
        raise FileExistsError(f"{', '.join(exist)} exist(s); ldvkit init never overwrites a file: remove or rename "
                              f"it{hint}")
    plan = plan_folder(folder, args.pattern, args.channels, args.skip_unmatched)
    texts = {folder / MANIFEST: manifest_text(plan["rows"])}
    if not args.manifest_only:
        text = experiment_template(plan, args.case)
        parse_experiment(text, source="the experiment.toml template")       # it must read back
        texts[folder / EXPERIMENT] = text
    written = []
    try:
        for path, text in texts.items():
            _write_new(path, text)
            written.append(path)
    except BaseException:
        for p in written:                       # both or neither
            p.unlink()
        raise
    if not args.quiet:
        rows = plan["rows"]
        parts = sorted({r[1] for r in rows})
        reps = sorted({r[2] for r in rows})
        msg = [f"ldvkit init: pattern {plan['pattern']!r} ({plan['how']}); {len(rows)} shot(s), particles "
               f"{parts[0]}-{parts[-1]} ({len(parts)}), repetitions {reps[0]}-{reps[-1]}"]
        if plan["per_channel"]:
            msg.append(f"  one file per channel: {{channel}} {plan['per_channel'][0]!r} taken as the LDV, "
                       f"{plan['per_channel'][1]!r} as the trigger (a guess; --channels to change)")
        if plan["other_channels"]:
            msg.append(f"  {len(plan['other_channels'])} file(s) of other channels left out, e.g. "
                       f"{plan['other_channels'][0]}")
        if plan["copies"]:
            msg.append(f"  {len(plan['copies'])} byte-identical cop(ies) left out, e.g. {plan['copies'][0][1]} "
                       f"(same as {plan['copies'][0][0]})")
        if plan["unmatched"]:
            msg.append(f"  {len(plan['unmatched'])} data file(s) matched nothing and were left out, e.g. "
                       f"{plan['unmatched'][0]}")
        if plan["unreadable"]:
            f, why = next(iter(plan["unreadable"].items()))
            msg.append(f"  {len(plan['unreadable'])} file(s) could not be read (listed anyway), e.g. {why}")
        msg.append(f"  wrote {', '.join(str(p) for p in written)}"
                   + ("" if args.manifest_only else
                      f"; edit experiment.toml ([chain], [ldv] scale and angle, channels: LDV "
                      f"{plan['ldv_channel']!r}, trigger {plan['trigger_channel']!r}), then "
                      f"`ldvkit report {folder} -o OUT`"))
        print("\n".join(msg), file=sys.stdout)
    return 0
