// The compiled module facesynth._facesynth: its exceptions and version, and the bindings of each file.
#include <facesynth/errors.h>
#include <facesynth/face_layout.h>

#include "bindings.h"

using namespace facesynth;
using namespace facesynth::python;

PYBIND11_MODULE(_facesynth, m) {
  m.doc() = "facesynth native core: detail-preserving facial expression synthesis (bindings only).";
  m.attr("__version__") = FACESYNTH_VERSION;
  m.attr("DLIB_POINT_COUNT") = kDlibPointCount;  // the points a performance (track, retarget) has

  static py::exception<FileError> file_error(m, "FileError", PyExc_OSError);
  file_error.attr("__doc__") =
      "A file or folder that cannot be read, parsed or written (an OSError); the message "
      "starts with the path.";
  py::register_exception_translator([](std::exception_ptr pointer) {
    try {
      if (pointer) std::rethrow_exception(pointer);
    } catch (const FileError& error) {
      PyErr_SetString(file_error.ptr(), error.what());
    } catch (const cv::Exception& error) {
      PyErr_SetString(PyExc_RuntimeError, error.what());
    }
  });

  bind_pyramid(m);
  bind_option_tables(m);
  bind_model(m);
  bind_uv_maps(m);
  bind_files_and_alignment(m);
  bind_performance(m);
  bind_arkit(m);
}
