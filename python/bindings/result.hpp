// What a fit made through Python keeps (magrec.Reconstruction): the library's Reconstruction, the
// session environment it was fitted on (for attitude_at: the motion at other times from the
// integrator's dense output), the element set used and the report.json text exactly as the CLI
// writes it. Units: those of report.json and motion.csv (docs/design.md §4), seconds since t1.
#pragma once

#include <pybind11/pybind11.h>

#include <memory>
#include <string>
#include <vector>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/environment/session_environment.hpp"
#include "magrec/estimate/reconstruct.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/io/motion_csv.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec::python {

namespace py = pybind11;

struct FitOutcome {
  std::shared_ptr<const IgrfModel> field;  // a custom coefficient table the environment points to (else null)
  std::shared_ptr<const SessionEnvironment> environment;
  Reconstruction reconstruction;
  IntegratorOptions integrator;
  Tle tle;
  std::string report_json;            // the report.json text the CLI writes for the same fit
  std::vector<MotionRecord> motion;   // at the samples used (motion.csv)
};

void define_result(py::module_& m);

}  // namespace magrec::python
