"""`kedro airflow create` (kedro-airflow) turns ``__default__`` into an Airflow DAG naming every node."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys

import pytest
from kedro.framework.project import configure_project

from night_pipeline.pipeline_registry import register_pipelines

pytest.importorskip("kedro_airflow")


def _node_names_in(dag_source: str) -> list[str]:
    names = []
    for group in re.findall(r"node_names=\[(.*?)\]", dag_source, flags=re.S):
        names += re.findall(r"[\"']([^\"']+)[\"']", group)
    return names


@pytest.mark.parametrize("group_by", [None, "memory"])
def test_the_dag_of_default_names_every_node(tmp_path, project_copier, group_by):
    project = project_copier(tmp_path / "project")
    target = tmp_path / "dags"
    command = [sys.executable, "-m", "kedro", "airflow", "create", "--env", "test",
               "--target-dir", str(target)]
    if group_by:
        command += ["--group-by", group_by]
    done = subprocess.run(command, cwd=project, env={**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"},
                          capture_output=True, text=True, timeout=180, check=False)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    dags = list(target.glob("*.py"))
    assert len(dags) == 1
    source = dags[0].read_text()
    ast.parse(source)  # valid Python
    assert 'pipeline_name = "__default__"' in source and 'env = "test"' in source
    configure_project("night_pipeline")
    expected = {n.name for n in register_pipelines()["__default__"].nodes}
    named = _node_names_in(source)
    assert set(named) == expected
    assert len(named) == len(expected)  # each node in exactly one Airflow task
    if group_by == "memory":  # nodes passing in-memory data share a task
        assert source.count("@task(") < len(expected)
