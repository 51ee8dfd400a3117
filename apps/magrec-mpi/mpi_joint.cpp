// libmagrec_mpi.so, the joint fit (`mpirun -np R magrec batch MANIFEST --joint ...`): the
// sessions' integrations with sensitivities, the cost of each evaluation, spread over the ranks.
//
// Rank 0 runs joint_fit() with a JointSessionPredictor (estimate/joint_predictor.hpp) that, before
// each evaluation, sends every session's point (18 doubles, copied exactly) to the rank that owns
// the session, integrates its own sessions meanwhile, and receives ĥ (3 x N_k) and the 3N_k x 15
// Jacobian back as raw doubles; the fit caches them under the point as it caches its own, so
// joint.json is byte-identical for any R and any --threads. Ownership is static: sessions by
// N_k, longest first, each to the least-loaded rank (rank 0 included), so the same ranks always
// integrate the same sessions. Ranks 1..R-1 build the same sessions themselves
// (batch_joint_sessions() from their manifest and options and the batch's results rank 0 sends,
// reading the reports in the shared output directory), check them against rank 0's (ids and a
// hash of each session's times), and serve points until rank 0 stops the fit; then they wait for
// the end of the run (kTagDone, magrec_mpi_finish). All waits poll (mpi_common.hpp
// wait_politely), so idle ranks cost no core. A rank that cannot serve aborts the run
// (MPI_Abort) with a message rather than leaving rank 0 waiting.
#include <mpi.h>

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "../magrec/mpi_plugin.hpp"
#include "magrec/estimate/parameters.hpp"
#include "mpi_common.hpp"

namespace magrec_mpi_joint {

using magrec::JointSession;
using magrec::JointSessionPoint;
using magrec::JointSessionPrediction;
using namespace magrec::mpi;

// FNV-1a over the bits of a session's times: the workers' sessions must be rank 0's.
std::uint64_t times_hash(const std::vector<double>& t) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const double v : t) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    for (int b = 0; b < 8; ++b) {
      h ^= (bits >> (8 * b)) & 0xffU;
      h *= 1099511628211ULL;
    }
  }
  return h;
}

// The rank of every session: longest (N_k) first, each to the rank with the least work so far
// (the lowest rank on ties), whatever the timing.
std::vector<int> session_owners(const std::vector<JointSession>& sessions, int size) {
  std::vector<std::size_t> order(sessions.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  const auto n = [&](std::size_t k) { return sessions[k].model->times_s().size(); };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return n(a) > n(b); });
  std::vector<std::size_t> load(static_cast<std::size_t>(size), 0);
  std::vector<int> owner(sessions.size(), 0);
  for (const std::size_t k : order) {
    const auto least = std::min_element(load.begin(), load.end()) - load.begin();
    owner[k] = static_cast<int>(least);
    load[static_cast<std::size_t>(least)] += n(k);
  }
  return owner;
}

std::size_t reply_doubles(Eigen::Index n) {
  return static_cast<std::size_t>(3 + 3 * n + 3 * n * magrec::kNumFitParameters);
}

// Rank 0's predictor: one exchange per evaluation with every rank that owns a wanted session.
class MpiJointPredictor final : public magrec::JointSessionPredictor {
 public:
  MpiJointPredictor(const std::vector<JointSession>& sessions, int size)
      : size_(size), owner_(session_owners(sessions, size)), counts_(static_cast<std::size_t>(size), 0) {
    for (const JointSession& s : sessions) models_.push_back(s.model);
  }
  ~MpiJointPredictor() override {
    for (int w = 1; w < size_; ++w) MPI_Send(nullptr, 0, MPI_CHAR, w, kTagJointStop, MPI_COMM_WORLD);
  }
  MpiJointPredictor(const MpiJointPredictor&) = delete;
  MpiJointPredictor& operator=(const MpiJointPredictor&) = delete;

  void predict(const std::vector<char>& wanted, const std::vector<JointSessionPoint>& points,
               std::vector<JointSessionPrediction>& out) override {
    const std::size_t num_sessions = models_.size();
    std::vector<std::vector<double>> requests(static_cast<std::size_t>(size_));
    std::vector<MPI_Request> pending;
    replies_.resize(num_sessions);
    // Replies are matched in the order they are posted: per rank, sessions in increasing k, the
    // order of its request.
    for (std::size_t k = 0; k < num_sessions; ++k) {
      if (wanted[k]) ++counts_[static_cast<std::size_t>(owner_[k])];
      if (!wanted[k] || owner_[k] == 0) continue;
      std::vector<double>& r = requests[static_cast<std::size_t>(owner_[k])];
      if (r.empty()) r.push_back(0.0);
      r[0] += 1.0;
      r.push_back(static_cast<double>(k));
      const auto packed = magrec::pack_joint_point(points[k]);
      r.insert(r.end(), packed.begin(), packed.end());
      replies_[k].resize(reply_doubles(static_cast<Eigen::Index>(models_[k]->times_s().size())));
      pending.emplace_back();
      MPI_Irecv(replies_[k].data(), static_cast<int>(replies_[k].size()), MPI_DOUBLE, owner_[k], kTagJointPrediction,
                MPI_COMM_WORLD, &pending.back());
    }
    for (int w = 1; w < size_; ++w) {
      std::vector<double>& r = requests[static_cast<std::size_t>(w)];
      if (r.empty()) continue;
      pending.emplace_back();
      MPI_Isend(r.data(), static_cast<int>(r.size()), MPI_DOUBLE, w, kTagJointPoints, MPI_COMM_WORLD, &pending.back());
    }
    for (std::size_t k = 0; k < num_sessions; ++k)
      if (wanted[k] && owner_[k] == 0) magrec::predict_joint_session(*models_[k], points[k], out[k]);
    wait_politely([&] {
      int flag = 0;
      MPI_Testall(static_cast<int>(pending.size()), pending.data(), &flag, MPI_STATUSES_IGNORE);
      return flag != 0;
    });
    for (std::size_t k = 0; k < num_sessions; ++k) {
      if (!wanted[k] || owner_[k] == 0) continue;
      const std::vector<double>& r = replies_[k];
      const auto n = static_cast<Eigen::Index>(models_[k]->times_s().size());
      if (static_cast<std::size_t>(r[0]) != k) {
        std::fprintf(stderr, "magrec: MPI: session %zu's prediction came back as session %g's\n", k, r[0]);
        MPI_Abort(MPI_COMM_WORLD, 3);
      }
      out[k].ok = r[1] != 0.0;
      if (!out[k].ok) continue;
      const auto columns = static_cast<Eigen::Index>(r[2]);
      out[k].h_model_nT = Eigen::Map<const Eigen::Matrix3Xd>(r.data() + 3, 3, n);
      out[k].jacobian = Eigen::Map<const Eigen::MatrixXd>(r.data() + 3 + 3 * n, 3 * n, columns);
    }
  }

  std::string summary() const override {
    std::string per_rank;
    std::size_t total = 0;
    for (std::size_t r = 0; r < counts_.size(); ++r) {
      per_rank += fmt::format("{}{} on rank {}", r == 0 ? "" : ", ", counts_[r], r);
      total += counts_[r];
    }
    return fmt::format("{} session integrations over {} MPI ranks ({})", total, size_, per_rank);
  }

 private:
  int size_;
  std::vector<int> owner_;
  std::vector<std::size_t> counts_;  // integrations per rank, for summary()
  std::vector<std::shared_ptr<const magrec::ForwardModel>> models_;
  std::vector<std::vector<double>> replies_;
};

// A worker's joint fit: the sessions it built, and the points it is sent.
struct WorkerJoint {
  bool active = false;
  magrec::BatchJointSessions joint;
};

void start_joint(const magrec::BatchManifest& manifest, const magrec::BatchOptions& options,
                 const nlohmann::json& message, WorkerJoint& w) {
  std::vector<magrec::BatchSessionResult> results;
  for (const nlohmann::json& r : message.at("results")) results.push_back(magrec::batch_result_from_json(r));
  w.joint = magrec::batch_joint_sessions(manifest, results, options, message.at("shared").get<std::string>());
  const nlohmann::json& ids = message.at("ids");
  const nlohmann::json& hashes = message.at("times_hash");
  if (ids.size() != w.joint.sessions.size())
    throw std::runtime_error(
        fmt::format("joint fit: this rank built {} sessions, rank 0 {}: do all ranks see the "
                    "same files?",
                    w.joint.sessions.size(), ids.size()));
  for (std::size_t k = 0; k < ids.size(); ++k)
    if (ids[k].get<std::string>() != w.joint.ids[k] ||
        hashes[k].get<std::uint64_t>() != times_hash(w.joint.sessions[k].model->times_s()))
      throw std::runtime_error(
          fmt::format("joint fit: session {} ('{}') differs from rank 0's: do all ranks see the "
                      "same files?",
                      k + 1, w.joint.ids[k]));
  w.active = true;
}

// Integrates the sessions a request names and sends each result as soon as it is there.
void serve_points(const std::vector<double>& request, const WorkerJoint& w) {
  if (!w.active) throw std::runtime_error("joint fit: points before the sessions");
  const auto count = static_cast<std::size_t>(request.at(0));
  if (request.size() != 1 + count * (1 + magrec::kJointPointDoubles))
    throw std::runtime_error("joint fit: a malformed request");
  std::vector<std::vector<double>> replies(count);
  std::vector<MPI_Request> pending(count);
  for (std::size_t i = 0; i < count; ++i) {
    const double* at = request.data() + 1 + i * (1 + magrec::kJointPointDoubles);
    const auto k = static_cast<std::size_t>(at[0]);
    if (k >= w.joint.sessions.size()) throw std::runtime_error("joint fit: a request for an unknown session");
    const magrec::ForwardModel& model = *w.joint.sessions[k].model;
    JointSessionPrediction p;
    magrec::predict_joint_session(model, magrec::unpack_joint_point(at + 1), p);
    const auto n = static_cast<Eigen::Index>(model.times_s().size());
    std::vector<double>& r = replies[i];
    r = {static_cast<double>(k), p.ok ? 1.0 : 0.0, 0.0};
    if (p.ok) {
      if (p.h_model_nT.cols() != n || p.jacobian.rows() != 3 * n || p.jacobian.cols() > magrec::kNumFitParameters)
        throw std::runtime_error(fmt::format("joint fit: session {}'s model gave a {} x {} Jacobian for {} times",
                                             k + 1, p.jacobian.rows(), p.jacobian.cols(), n));
      r[2] = static_cast<double>(p.jacobian.cols());
      r.insert(r.end(), p.h_model_nT.data(), p.h_model_nT.data() + p.h_model_nT.size());
      r.insert(r.end(), p.jacobian.data(), p.jacobian.data() + p.jacobian.size());
    }
    MPI_Isend(r.data(), static_cast<int>(r.size()), MPI_DOUBLE, 0, kTagJointPrediction, MPI_COMM_WORLD, &pending[i]);
  }
  wait_politely([&] {
    int flag = 0;
    MPI_Testall(static_cast<int>(pending.size()), pending.data(), &flag, MPI_STATUSES_IGNORE);
    return flag != 0;
  });
}

}  // namespace magrec_mpi_joint

namespace magrec::mpi {

void serve_until_done(const BatchManifest& manifest, const BatchOptions& options) {
  magrec_mpi_joint::WorkerJoint joint;
  for (;;) {
    MPI_Status status;
    wait_politely([&] {
      int flag = 0;
      MPI_Iprobe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
      return flag != 0;
    });
    const int tag = status.MPI_TAG;
    if (tag == kTagJointPoints) {
      int count = 0;
      MPI_Get_count(&status, MPI_DOUBLE, &count);
      std::vector<double> request(static_cast<std::size_t>(count));
      MPI_Recv(request.data(), count, MPI_DOUBLE, 0, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      magrec_mpi_joint::serve_points(request, joint);
      continue;
    }
    int bytes = 0;
    MPI_Get_count(&status, MPI_CHAR, &bytes);
    std::string payload(static_cast<std::size_t>(bytes), '\0');
    MPI_Recv(payload.data(), bytes, MPI_CHAR, 0, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (tag == kTagDone) return;
    if (tag == kTagJointStop) {
      joint = {};
    } else if (tag == kTagJointStart) {
      magrec_mpi_joint::start_joint(manifest, options, nlohmann::json::parse(payload), joint);
    } else {
      throw std::runtime_error(fmt::format("unexpected message (tag {}) from rank 0", tag));
    }
  }
}

}  // namespace magrec::mpi

extern "C" __attribute__((visibility("default"))) void magrec_mpi_joint_predictor(
    const std::vector<magrec::BatchSessionResult>* results, const std::string* shared,
    const std::vector<magrec::JointSession>* sessions, std::shared_ptr<magrec::JointSessionPredictor>* predictor) {
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (size == 1) return;
  nlohmann::json message = {{"shared", *shared}, {"results", nlohmann::json::array()}};
  for (const magrec::BatchSessionResult& r : *results) message["results"].push_back(magrec::batch_result_to_json(r));
  nlohmann::json ids = nlohmann::json::array(), hashes = nlohmann::json::array();
  for (const magrec::JointSession& s : *sessions) {
    ids.push_back(s.id);
    hashes.push_back(magrec_mpi_joint::times_hash(s.model->times_s()));
  }
  message["ids"] = ids;
  message["times_hash"] = hashes;
  const std::string payload = message.dump();
  std::vector<MPI_Request> pending(static_cast<std::size_t>(size - 1));
  for (int w = 1; w < size; ++w)
    MPI_Isend(payload.data(), static_cast<int>(payload.size()), MPI_CHAR, w, magrec::mpi::kTagJointStart,
              MPI_COMM_WORLD, &pending[static_cast<std::size_t>(w - 1)]);
  magrec::mpi::wait_politely([&] {
    int flag = 0;
    MPI_Testall(static_cast<int>(pending.size()), pending.data(), &flag, MPI_STATUSES_IGNORE);
    return flag != 0;
  });
  *predictor = std::make_shared<magrec_mpi_joint::MpiJointPredictor>(*sessions, size);
}

extern "C" __attribute__((visibility("default"))) void magrec_mpi_finish() {
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  for (int w = 1; w < size; ++w) MPI_Send(nullptr, 0, MPI_CHAR, w, magrec::mpi::kTagDone, MPI_COMM_WORLD);
  MPI_Finalize();
}
