"""manifest.json's provenance: the repositories' SHAs (never null), plugins, libraries, seeds."""

import json
import subprocess
from importlib.metadata import entry_points, version

from ffntsm_cli.app.runner import run_experiment
from ffntsm_cli.app.sweep import run_sweep
from ffntsm_cli.config import load_experiment
from ffntsm_cli.report import provenance as prov

from .conftest import CONFIGS, ROOT, SHORT, write


def _git(cwd, *args):
    return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=cwd,
                          capture_output=True, text=True, check=True).stdout.strip()


def test_config_outside_a_repository_says_so_and_the_package_sha_is_its_checkout(tmp_path):
    cfg = write(tmp_path, SHORT)
    run_experiment(cfg, out=tmp_path / "run")
    m = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert m["config_git"] == {"sha": prov.NOT_IN_GIT}
    assert m["ffntsm"]["version"] == version("ffntsm_cli")
    if (ROOT / ".git").exists():  # an editable install from this checkout
        assert m["ffntsm"]["git"]["sha"] == _git(ROOT, "rev-parse", "HEAD")
    assert list(m)[-1] == "success"


def test_config_in_a_repository_records_that_repositorys_commit(tmp_path):
    repo = tmp_path / "exp"
    repo.mkdir()
    _git(repo, "init", "-q")
    cfg = write(repo, SHORT)
    _git(repo, "add", "x.yaml")
    _git(repo, "commit", "-q", "-m", "config")
    sha = _git(repo, "rev-parse", "HEAD")
    assert prov.git_state(cfg) == {"sha": sha, "dirty": False}
    cfg.write_text(SHORT.replace("0.5}", "0.4}"))
    assert prov.git_state(cfg) == {"sha": sha, "dirty": True}
    run_experiment(cfg, out=tmp_path / "run")
    m = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert m["config_git"] == {"sha": sha, "dirty": True}


def test_every_plugin_is_recorded_with_its_distribution_and_version():
    recorded = prov.plugin_distributions()
    for group in ("ffntsm.plants", "ffntsm.controllers", "ffntsm.reports", "ffntsm.estimators"):
        names = {ep.name: ep for ep in entry_points(group=group)}
        assert set(recorded[group]) == set(names)
        for name, ep in names.items():
            assert recorded[group][name] == {"distribution": ep.dist.metadata["Name"],
                                             "version": ep.dist.version, "object": ep.value}
    assert recorded["ffntsm.controllers"]["proposed"]["version"] == version("ffntsm_cli")


def test_libraries_and_cpu_are_recorded():
    libs = prov.library_versions()
    for name in ("numpy", "numba", "llvmlite", "scipy"):
        assert libs[name] == version(name)
    c = prov.cpu()
    assert c["model"] and c["machine"] and c["llvm_host_cpu"] and c["cores"] >= 1


def test_seeds_are_those_of_the_evidence_and_the_sweep(tmp_path):
    cfg = write(tmp_path, SHORT)
    run_experiment(cfg, out=tmp_path / "run")
    assert json.loads((tmp_path / "run" / "manifest.json").read_text())["seeds"] == {}
    run_sweep(cfg, over=["controllers.0.alpha1=uniform(0.5, 3)"], mode="random", samples=2,
              seed=7, executor="local", plot=False, out=tmp_path / "sweep")
    assert json.loads((tmp_path / "sweep" / "manifest.json").read_text())["seeds"] == {
        "sweep.seed": 7}

    evidence, _ = load_experiment(CONFIGS / "fixed_time_evidence.yaml")
    assert prov.seeds(evidence) == {"evidence.seed": evidence.evidence.seed}
