"""The ``paper`` pipeline: the seeds' two Mask R-CNN models under their namespaces, with every
parameter it reads present in ``conf/paper``."""

from __future__ import annotations

from kedro.framework.project import configure_project

from night_pipeline.pipeline_registry import register_pipelines
from night_pipeline.pipelines.paper import PAPER_MODELS


def test_the_paper_pipeline_trains_both_models_and_feeds_one_instances_table():
    configure_project("night_pipeline")
    pipelines = register_pipelines()
    paper, default = pipelines["paper"], pipelines["__default__"]
    names = {n.name for n in paper.nodes}
    for model in PAPER_MODELS:
        assert {f"{model}.train_segmentation_model", f"{model}.evaluate_segmentation_model",
                f"{model}.predict_instances"} <= names
    assert "detector.train_segmentation_model" not in names
    select = next(n for n in paper.nodes if n.name == "select_instances")
    assert set(select.inputs) >= {f"segmentation_instances_{m}" for m in PAPER_MODELS}
    # everything else is the default pipeline's
    others = {n.name for n in default.nodes if not n.name.startswith("detector.")}
    assert others <= names and len(names) == len(others) + 3 * len(PAPER_MODELS)


def test_every_parameter_the_paper_pipeline_reads_is_in_conf_paper(tmp_path, project_catalog):
    catalog = project_catalog(tmp_path / "p", "paper")
    wanted = {i for n in register_pipelines()["paper"].nodes for i in n.inputs if i.startswith("params:")}
    missing = sorted(p for p in wanted if p not in catalog)
    assert not missing, missing
    semantic = catalog.load("params:segmentation.models.semantic")
    assert semantic["classes"] == ["traffic_sign", "street_lamp"]
    assert semantic["model"]["backbone"] == "resnet101"
