"""Runs the pytest suite for CTest (Python.Pytest); exit 77 (skipped) when
pytest or NumPy is not installed, with the reason."""
import sys

try:
    import numpy  # noqa: F401
    import pytest
except ImportError as e:
    print(f"python tests skipped: {e} (install python3-pytest and python3-numpy)")
    sys.exit(77)

sys.exit(pytest.main(["-q", "-p", "no:cacheprovider", *sys.argv[1:]]))
