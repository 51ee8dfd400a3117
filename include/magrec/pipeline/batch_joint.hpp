// The joint fit of a batch (`magrec batch --joint lambda,mu,...`): the good sessions of a batch
// fitted together with the named parameters shared (estimate/joint_fit.hpp), each started from
// its own fit, and the result as joint.json.
//
// Each session is rebuilt from its files with the options it was fitted with, on the samples its
// own fit used (the ones its report lists as rejected are left out), with the calibration mode
// of its fit when all sessions agree (else none, with a warning). Sessions that are not good
// (suspect, not converged, failed) are left out and named in the warnings.
//
// Under mpirun the sessions' integrations are spread over the ranks (a JointSessionPredictor from
// apps/magrec-mpi/, whose ranks build the same sessions with batch_joint_sessions()).
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "magrec/estimate/joint_consistency.hpp"
#include "magrec/estimate/joint_fit.hpp"
#include "magrec/pipeline/batch.hpp"

namespace magrec {

struct BatchJointFit {
  JointFitResult result;
  std::vector<std::string> ids;  // the sessions fitted jointly, in manifest order
  std::vector<std::string> warnings;
  // The joint Φ against the sessions' separate fits (their reports): suspect when the sessions
  // disagree on the shared parameters (its reason is then also the first warning).
  JointConsistency consistency;
  std::vector<SeparateFit> separate;  // per session, from its report.json
};

// The joint problem of a batch, before it is fitted: the good sessions in manifest order, the
// fit's options, and the warnings so far. The same inputs give the same sessions (in every MPI
// rank). Throws InputError when fewer than one good session remain or the names are not shareable.
struct BatchJointSessions {
  std::vector<JointSession> sessions;
  JointFitOptions options;
  std::vector<std::string> ids;
  std::vector<std::string> warnings;
};
BatchJointSessions batch_joint_sessions(const BatchManifest& manifest, const std::vector<BatchSessionResult>& results,
                                        const BatchOptions& options, const std::string& shared);

// Makes the predictor of the sessions' integrations (JointFitOptions::predictor), or null for
// threads.
using JointPredictorFactory =
    std::function<std::shared_ptr<JointSessionPredictor>(const std::vector<JointSession>& sessions)>;

// batch_joint_sessions(), then joint_fit() (with the predictor `predictor` makes, when given), then
// joint_consistency() against the sessions' own fits.
BatchJointFit run_batch_joint_fit(const BatchManifest& manifest, const std::vector<BatchSessionResult>& results,
                                  const BatchOptions& options, const std::string& shared,
                                  const JointPredictorFactory& predictor = {});

// joint.json (docs/cli.md "magrec batch"): the shared parameters with σ, then each session's
// own, the fit's Φ, degrees of freedom, σ, convergence, the consistency test and its verdict, the
// full covariance and the warnings.
nlohmann::json batch_joint_to_json(const BatchJointFit& joint);

}  // namespace magrec
