"""Inputs are data, never code: config, spec and data files are parsed, not executed, and
file paths in a config are taken from the config file's folder.

- The package source has no pickle (or marshal, shelve, dill, cloudpickle) import, no
  ``eval``/``exec``/``compile``/``__import__`` call, no ``allow_pickle=True``, no
  ``yaml.load``/``os.system``/``shell=True``: checked on the syntax tree of every module, so
  docstrings that mention them do not count, and the checker is itself tested on a snippet.
- Chunk files of a sweep store hold plain arrays (strings as fixed-width unicode) and load
  with ``allow_pickle=False``; a pickled array in a chunk is refused, not run.
- A TOML value that looks like code stays a string and is rejected by validation.
- An aero table named by a relative path is read from the config file's folder, whatever
  the working directory (a decoy file of the same name there is ignored), and the output
  file records the absolute path, so ``simulate --from`` finds the same table.
"""

import ast
import json
import math
from pathlib import Path

import numpy as np
import pytest

import iadsim
from iadsim import config, io
from iadsim.aero.tabulated import TabulatedAero, read_aero_table_csv
from iadsim.cli import main
from iadsim.errors import InputError
from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep.store import ChunkStore

PACKAGE = Path(iadsim.__file__).resolve().parent
UNSAFE_MODULES = {"pickle", "cPickle", "_pickle", "dill", "cloudpickle", "marshal", "shelve",
                  "jsonpickle", "joblib"}
UNSAFE_CALLS = {"eval", "exec", "compile", "__import__", "execfile"}
UNSAFE_ATTRIBUTES = {("yaml", "load"), ("yaml", "unsafe_load"), ("os", "system"),
                     ("os", "popen"), ("pd", "read_pickle"), ("pandas", "read_pickle")}


def unsafe_uses(source: str, filename: str = "<snippet>") -> list[str]:
    """Unsafe constructs in Python ``source``, as 'file:line what'."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        where = f"{filename}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Import):
            found += [f"{where} import {a.name}" for a in node.names
                      if a.name.split(".")[0] in UNSAFE_MODULES]
        elif isinstance(node, ast.ImportFrom) and node.module and \
                node.module.split(".")[0] in UNSAFE_MODULES:
            found.append(f"{where} from {node.module} import")
        elif isinstance(node, ast.Call):
            func = node.func
            if isinstance(func, ast.Name) and func.id in UNSAFE_CALLS:
                found.append(f"{where} {func.id}()")
            if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) and \
                    (func.value.id, func.attr) in UNSAFE_ATTRIBUTES:
                found.append(f"{where} {func.value.id}.{func.attr}()")
            for keyword in node.keywords:
                if keyword.arg in ("allow_pickle", "shell") and \
                        isinstance(keyword.value, ast.Constant) and keyword.value.value is True:
                    found.append(f"{where} {keyword.arg}=True")
    return found


def test_the_checker_finds_each_unsafe_construct():
    snippet = "\n".join([
        "import pickle", "from marshal import loads", "import dill.settings",
        "eval('1 + 1')", "exec('x = 1')", "__import__('os')",
        "np.load('a.npy', allow_pickle=True)", "subprocess.run('ls', shell=True)",
        "yaml.load(text)", "os.system('ls')",
        "re.compile('x')", "np.load('a.npy', allow_pickle=False)", "text = 'eval(x)'",
    ])
    found = unsafe_uses(snippet)
    assert len(found) == 10, found  # the last three lines are safe
    assert not any(":11 " in item or ":12 " in item or ":13 " in item for item in found)


def test_package_source_neither_unpickles_nor_evaluates():
    modules = sorted(PACKAGE.rglob("*.py"))
    assert len(modules) > 30 and PACKAGE / "config" / "__init__.py" in modules
    found = [item for path in modules
             for item in unsafe_uses(path.read_text(encoding="utf-8"),
                                     str(path.relative_to(PACKAGE)))]
    assert found == []


# ----------------------------------------------------------------------------- chunk files


def chunk_arrays(size=3):
    arrays = sweep_dataset.empty_results(size)
    arrays["case_index"] = np.arange(size, dtype=np.int64)
    arrays["status"][:] = ["success", "failed", "success"]
    arrays["message"][1] = "The maximum number of solver steps was reached — ünïcode"
    arrays["final_alpha_deg"][:] = [1.5, math.nan, -2.25]
    arrays["fit_accepted"][:] = [True, False, True]
    return arrays


def test_chunk_files_hold_plain_arrays_that_load_without_pickle(tmp_path):
    store = ChunkStore(tmp_path / "store", "0123456789abcdef")
    arrays = chunk_arrays()
    assert arrays["status"].dtype == object  # what a chunk computation hands the store
    path = store.write(0, arrays)
    with np.load(path, allow_pickle=False) as data:  # raises on any pickled (object) array
        loaded = {name: data[name] for name in data.files}
    assert set(loaded) == set(arrays)
    for name, values in loaded.items():
        assert values.dtype != object, name
        np.testing.assert_array_equal(values, np.asarray(arrays[name]).astype(values.dtype))
    assert loaded["status"].dtype.kind == "U"
    assert loaded["message"][1] == arrays["message"][1]
    back = store.read(0)
    assert back["final_alpha_deg"][0] == 1.5 and np.isnan(back["final_alpha_deg"][1])


def test_a_pickled_array_in_a_chunk_is_refused(tmp_path):
    store = ChunkStore(tmp_path / "store", "0123456789abcdef")
    store.directory.mkdir()
    with store.path(0).open("wb") as stream:  # np.savez pickles object arrays
        np.savez(stream, case_index=np.arange(1), status=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ValueError, match="allow_pickle"):
        store.read(0)


def test_the_manifest_is_json(tmp_path):
    store = ChunkStore(tmp_path / "store", "0123456789abcdef")
    store.write_manifest({"chunks": [{"index": 0, "solver": "tsit5", "cases": [0, 1]}]})
    manifest = json.loads(store.manifest_path.read_text())
    assert manifest["spec_hash"] == "0123456789abcdef"
    assert store.read_manifest()["chunks"][0]["cases"] == [0, 1]


# ----------------------------------------------------------------------------- TOML values


CODE = "__import__('pathlib').Path('PWNED').touch()"


def test_code_in_a_config_value_is_a_string_and_is_rejected(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "run.toml"
    path.write_text(f'[interface]\nkappa_hat = "{CODE}"\neta_hat = 2.0\n')
    with pytest.raises(InputError) as error:
        config.load(path)
    assert error.value.field == "interface.kappa_hat" and error.value.value == CODE
    assert not (tmp_path / "PWNED").exists()


def test_code_in_a_sweep_spec_value_is_a_string_and_is_rejected(tmp_path, monkeypatch):
    from iadsim.sweep import spec as sweep_spec

    monkeypatch.chdir(tmp_path)
    path = tmp_path / "sweep.toml"
    path.write_text(f'[case]\npreset = "constant-velocity"\n[interface]\neta_hat = "{CODE}"\n'
                    '[[sweep.axis]]\npath = "interface.kappa_hat"\nvalues = [1.0, 2.0]\n')
    with pytest.raises(InputError, match="eta_hat"):
        sweep_spec.load(path)
    assert not (tmp_path / "PWNED").exists()


# ----------------------------------------------------------------------------- relative paths


TABLE_CSV = ("alpha_deg,mach,ca,cn,cm\n"
             "0,2,1.5,0,0\n10,2,1.4,{cn10},-0.05\n20,2,1.3,{cn20},-0.1\n"
             "0,6,1.6,0,0\n10,6,1.5,{cn10},-0.05\n20,6,1.4,{cn20},-0.1\n")
RUN_TOML = """\
[vehicle]
preset = "paper"
cmq = "neutral"

[vehicle.aeroshell.aero]
model = "table"
file = "tables/shell.csv"

[interface]
kappa_hat = 3.0
eta_hat = 2.0

[case]
preset = "constant-velocity"
duration_s = 0.2
"""


@pytest.fixture
def folders(tmp_path, monkeypatch):
    """A config in configs/ naming tables/shell.csv, and the working directory elsewhere/,
    which holds a decoy tables/shell.csv with other numbers."""
    configs, elsewhere = tmp_path / "configs", tmp_path / "elsewhere"
    (configs / "tables").mkdir(parents=True)
    (elsewhere / "tables").mkdir(parents=True)
    (configs / "tables" / "shell.csv").write_text(TABLE_CSV.format(cn10=0.1, cn20=0.2))
    (elsewhere / "tables" / "shell.csv").write_text(TABLE_CSV.format(cn10=0.7, cn20=1.4))
    (configs / "run.toml").write_text(RUN_TOML)
    monkeypatch.chdir(elsewhere)
    return configs, elsewhere


def test_an_aero_table_path_is_relative_to_the_config_file(folders):
    configs, _ = folders
    run = config.load(Path("..") / "configs" / "run.toml")
    model = run.vehicle.aeroshell.aero
    assert isinstance(model, TabulatedAero)
    expected = read_aero_table_csv(configs / "tables" / "shell.csv")
    np.testing.assert_array_equal(model.cn, expected.cn)
    assert float(model.cn[1, 0]) == pytest.approx(0.1)  # not the decoy's 0.7
    recorded = run.source["vehicle"]["aeroshell"]["aero"]["file"]
    assert Path(recorded).is_absolute()
    assert Path(recorded) == (configs / "tables" / "shell.csv").resolve()


def test_a_missing_relative_table_names_the_config_folder(folders):
    configs, _ = folders
    (configs / "tables" / "shell.csv").unlink()
    with pytest.raises(OSError) as error:  # the decoy in the working directory is not used
        config.load(configs / "run.toml")
    assert str(configs / "tables" / "shell.csv") in str(error.value)


def test_a_case_with_a_relative_table_reruns_from_its_output_anywhere(folders, tmp_path,
                                                                      monkeypatch):
    configs, elsewhere = folders
    first = elsewhere / "first.nc"
    assert main(["simulate", str(Path("..") / "configs" / "run.toml"), "-o", str(first)]) == 0
    recorded = io.read_trajectory(first).attrs["config_toml"]
    assert str((configs / "tables" / "shell.csv").resolve()) in recorded
    assert "[solver]" in recorded and "rtol" in recorded  # the settings it ran with
    third = tmp_path / "third"
    third.mkdir()
    monkeypatch.chdir(third)  # neither the config's folder nor the first run's
    again = third / "again.nc"
    assert main(["simulate", "--from", str(first), "-o", str(again)]) == 0
    np.testing.assert_array_equal(io.read_trajectory(again)["alpha_deg"].values,
                                  io.read_trajectory(first)["alpha_deg"].values)
