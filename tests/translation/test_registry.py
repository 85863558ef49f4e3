import pytest

from night_pipeline.translation import TRANSLATORS, Translator, build_translator, load_translator


def test_registry_names_every_method():
    assert set(TRANSLATORS) == {
        "patch_pix2pix",
        "global_pix2pix",
        "todaygan",
        "histogram_matching",
        "clahe",
        "gamma_clahe",
    }
    for name, cls in TRANSLATORS.items():
        assert issubclass(cls, Translator) and cls.name == name


def test_unknown_names_and_missing_directories(tmp_path):
    with pytest.raises(ValueError, match="Unknown translation method 'cyclegan'"):
        build_translator("cyclegan")
    with pytest.raises(FileNotFoundError, match="translator.json"):
        load_translator(tmp_path)


def test_convert_before_fit_is_an_error():
    with pytest.raises(RuntimeError, match="before fit"):
        build_translator("histogram_matching").convert([])
