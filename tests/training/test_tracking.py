"""Run bookkeeping: the commit a result records, and which changes of the work tree make it dirty."""

import subprocess

from training.tracking import dirty_paths, git_commit, head, toplevel


def _repo(path):
    def git(*args):
        subprocess.run(["git", "-C", str(path), *args], check=True, capture_output=True)

    path.mkdir()
    git("init", "-q")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "--allow-empty", "-m", "start")
    return path


def test_a_commit_is_dirty_only_for_changes_outside_what_the_caller_writes(tmp_path):
    repo = _repo(tmp_path / "repo")
    commit = head(repo)
    assert commit is not None and len(commit) == 40 and toplevel(repo) == repo.resolve()
    assert git_commit(repo) == commit and dirty_paths(repo) == []
    (repo / "results").mkdir()
    (repo / "results" / "table.md").write_text("made by the run\n")
    assert git_commit(repo, repo / "results") == commit  # the caller's own output does not count
    assert git_commit(repo) == commit + "-dirty"
    assert dirty_paths(repo, untracked=False) == []  # untracked files count only when asked
    (repo / "code.py").write_text("x = 1\n")
    assert dirty_paths(repo, repo / "results") == ["?? code.py"]


def test_outside_git_nothing_is_made_up(tmp_path):
    assert head(tmp_path) is None and toplevel(tmp_path) is None
    assert git_commit(tmp_path) == "unknown" and dirty_paths(tmp_path) == []
