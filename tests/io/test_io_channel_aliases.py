"""A channel's name whichever export of the same record is read (issue 19, section 3): the file's own name is kept
(a Tek MSO CSV's ``REF7``, the ``.wfm``'s ``CH1``) and the name the other export gives it is an alias that an
experiment.toml may use; a name that is neither says, in the error, what the other export calls each channel.
"""
import numpy as np

from ldvkit import synth
from ldvkit.commands.inspect import inspect_file
from ldvkit.io import read_folder, read_shot


def test_tek_mso_csv_and_wfm_of_one_record(instrument_samples):
    csv = read_shot(instrument_samples / "tek_mso64_analog_waveform.csv")
    wfm = read_shot(instrument_samples / "tek_mso64_analog_waveform.wfm")
    assert list(csv.channels) == ["REF7"] and list(wfm.channels) == ["CH1"]          # the files' own names
    assert csv.meta.header["channel_aliases"] == {"REF7": ["CH1"]}                  # its .wfm's name
    assert "REF[1-8]" in wfm.meta.header["channel_aliases"]["CH1"]                  # the .wfm does not say
    np.testing.assert_allclose(csv.channels["REF7"], wfm.channels["CH1"], rtol=1e-6, atol=1e-6)
    row, = inspect_file(str(instrument_samples / "tek_mso64_analog_waveform.csv"))
    assert row["aliases"] == {"REF7": ["CH1"]}


def _ref_folder(tmp_path, ldv="CH1", trig="CH2"):
    """A Tek MSO CSV folder whose LDV column was saved as a reference (``TIME,REF1,CH2``), experiment.toml naming
    the channels `ldv` / `trig`."""
    run = synth.generate("AR2", repetitions=1, particles=[1, 2], n_beads=4, seed=3)
    folder = synth.write_folder(run, tmp_path / "d", format="tektronix")
    for p in folder.glob("p*.csv"):
        p.write_text(p.read_text().replace("\nTIME,CH1,CH2\n", "\nTIME,REF1,CH2\n"))
    exp = folder / "experiment.toml"
    text = exp.read_text()
    out, table = [], None
    for ln in text.splitlines():
        if ln.startswith("["):
            table = ln.strip("[] ")
        if table in ("ldv", "trigger") and ln.split("=")[0].strip() == "channel":
            ln = f'channel = "{ldv if table == "ldv" else trig}"'
        out.append(ln)
    exp.write_text("\n".join(out) + "\n")
    return folder, run


def test_experiment_may_name_the_other_exports_channel(tmp_path):
    folder, run = _ref_folder(tmp_path)                  # experiment.toml: CH1 (what the .wfm export says)
    back = read_folder(folder)
    assert back.errors == [] and len(back) == 2
    for orig, got in zip(run.shots, sorted(back, key=lambda s: s.meta.particle)):
        assert list(got.channels) == ["REF1", "CH2"]                                 # the file's own name kept
        assert got.meta.ldv_channel == "REF1" and got.meta.trigger_channel == "CH2"
        np.testing.assert_array_equal(got.ldv, orig.ldv)


def test_the_files_own_name_still_works(tmp_path):
    folder, _ = _ref_folder(tmp_path, ldv="REF1")
    back = read_folder(folder)
    assert back.errors == [] and all(s.meta.ldv_channel == "REF1" for s in back)


def test_unknown_name_says_what_the_other_export_calls_it(tmp_path):
    folder, _ = _ref_folder(tmp_path, ldv="CH3")
    back = read_folder(folder)
    assert len(back) == 0 and len(back.errors) == 2
    msg = back.errors[0][1]
    assert "LDV channel 'CH3'" in msg and "channels are ['REF1', 'CH2']" in msg
    assert "another export of the same record REF1 is 'CH1'" in msg


def test_alias_never_gives_both_roles_one_channel(instrument_samples, tmp_path):
    """A one-channel .wfm accepts any Tek source name, but not for the trigger when the LDV already is it."""
    import shutil
    folder, _ = _ref_folder(tmp_path, ldv="CH1", trig="REF7")
    for p in folder.glob("p*.csv"):
        p.unlink()
    shutil.copy(instrument_samples / "tek_mso64_analog_waveform.wfm", folder / "a.wfm")
    (folder / "shots.csv").write_text("file,particle,repetition\na.wfm,1,1\n")
    back = read_folder(folder)
    assert len(back) == 0 and "trigger channel 'REF7'" in back.errors[0][1]
    assert "CH1 is 'CH[1-8]'" in back.errors[0][1]
