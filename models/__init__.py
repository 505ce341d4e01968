"""The MJCF models, shipped as package data: ``models.MOUSE_XML``, ``models.SCENE_XML``."""

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent
MOUSE_XML = MODELS_DIR / "mouse.xml"
SCENE_XML = MODELS_DIR / "scene.xml"
