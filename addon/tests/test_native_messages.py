"""What the add-on says when its native module cannot load (addon/facesynth_blender/native.py, numpy- and
bpy-free), by plain pytest: the loader's real words for a system below the zip's floor."""
import importlib.util
import pathlib

_spec = importlib.util.spec_from_file_location(
    "native", pathlib.Path(__file__).parents[1] / "facesynth_blender" / "native.py")
native = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(native)


def test_a_c_library_below_the_floor_is_named_with_the_floor():
    error = ImportError("/lib64/libc.so.6: version `GLIBC_2.29' not found (required by .../_facesynth.so)")
    text = native._explain(error)
    assert "GLIBC_2.29" in text and "glibc 2.31" in text and "RHEL 9" in text


def test_a_cxx_library_below_the_floor_is_named_with_the_floor():  # RHEL 8: gcc 8's libstdc++
    error = ImportError("/lib64/libstdc++.so.6: version `GLIBCXX_3.4.26' not found (required by .../_facesynth.so)")
    text = native._explain(error)
    assert "GLIBCXX_3.4.26" in text and "gcc 9's libstdc++" in text
