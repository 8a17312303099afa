"""Only what pyproject.toml cannot say: the top-level data folders (fmus/ C sources and committed
nets, modelica_src/, ssp/ SSDs and tunings) go into the wheel as neurocosim/data/<same layout>,
where neurocosim.resources finds them when the package is installed. The checkout keeps one copy.
"""
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
DATA_DIRS = ("fmus", "modelica_src", "ssp")                       # = neurocosim.resources.DATA_DIRS
SUFFIXES = {".c", ".h", ".csv", ".json", ".md", ".mo", ".onnx", ".order", ".ssd"}
SKIP_DIRS = {"dist", "__pycache__"}                               # built FMUs are not data


def data_files():
    for top in DATA_DIRS:
        for path in sorted((ROOT / top).rglob("*")):
            rel = path.relative_to(ROOT)
            if path.is_file() and path.suffix in SUFFIXES and not SKIP_DIRS & set(rel.parts):
                yield rel


class BuildPyWithData(build_py):
    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):                 # editable: read from the checkout
            return
        target = Path(self.build_lib) / "neurocosim" / "data"
        for rel in data_files():
            (target / rel).parent.mkdir(parents=True, exist_ok=True)
            self.copy_file(str(ROOT / rel), str(target / rel))


setup(cmdclass={"build_py": BuildPyWithData})
