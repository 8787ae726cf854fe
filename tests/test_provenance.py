"""summary.json's provenance: the commit of saht's source when it runs from a git checkout."""

import shutil
import subprocess

import pytest

from saht.core.provenance import provenance, source_commit

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


def _git(root, *args):
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, check=True).stdout


def test_a_git_checkout_records_its_commit_and_whether_src_was_modified(tmp_path):
    package = tmp_path / "src" / "saht"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", "-A")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    head = _git(tmp_path, "rev-parse", "HEAD").strip()
    assert source_commit(package) == {"commit": head, "src_modified": False}
    (package / "__init__.py").write_text("x = 1\n")
    assert source_commit(package) == {"commit": head, "src_modified": True}


def test_a_copy_outside_git_records_no_commit(tmp_path):
    package = tmp_path / "src" / "saht"
    package.mkdir(parents=True)
    assert source_commit(package) == {"commit": None, "src_modified": None}
    assert source_commit(tmp_path / "site-packages" / "saht") == {"commit": None, "src_modified": None}


def test_provenance_names_saht_and_the_commit_keys():
    found = provenance()
    assert {"saht", "commit", "src_modified"} <= set(found)
