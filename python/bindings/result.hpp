// What a fit made through Python keeps (magrec.Reconstruction): the Session it was fitted on (its
// environment serves attitude_at: the motion at other times from the integrator's dense output),
// the library's SessionFit with the options it ran with, the report.json text exactly as the CLI
// writes it, and the motion at the samples. Units: those of report.json and motion.csv
// (docs/design.md §4), seconds since t1.
#pragma once

#include <pybind11/pybind11.h>

#include <memory>
#include <string>
#include <vector>

#include "magrec/io/motion_csv.hpp"
#include "magrec/pipeline/session.hpp"
#include "magrec/pipeline/session_fit.hpp"

namespace magrec::python {

namespace py = pybind11;

struct FitOutcome {
  std::shared_ptr<const Session> session;
  SessionFitOptions options;
  SessionFit fit;
  std::string report_json;           // session_report_json(), as `magrec fit` writes it
  std::vector<MotionRecord> motion;  // session_motion(): at the samples used (motion.csv)
};

void define_result(py::module_& m);

}  // namespace magrec::python
