// SI inputs and outputs of a session fit (--inertia-kg-m2, --fix m1..m3): the whole inertia fixes
// the same fit as --fix lambda, mu at its ratios, a dipole fixed in A m² the same fit as p fixed at
// m / (1000 I1), bit for bit; report.json's "physical" block against the parameters' own σ.
#include <gtest/gtest.h>

#include <filesystem>

#include "magrec/dynamics/seed_units.hpp"
#include "magrec/pipeline/session_fit.hpp"

namespace magrec {
namespace {

namespace fs = std::filesystem;
const std::string kAistSessionDir = std::string(MAGREC_SOURCE_DATA_DIR) + "/../examples/aist-2013-05-16/session";

SessionFitOptions si_options(const std::string& fix, const std::optional<InertiaInput>& inertia) {
  SessionFitOptions o;
  o.config.from = UtcInstant::parse("2013-05-16T20:30:00Z");
  o.config.to = UtcInstant::parse("2013-05-16T20:50:00Z");
  o.config.options.fixed = FixedParameters::parse(fix);
  o.config.inertia = inertia;
  o.initial_path = kAistSessionDir + "/truth.json";
  return o;
}

struct SiFitted {
  SessionFit fit;
  nlohmann::json report;
};

SiFitted run_si(const Session& s, const SessionFitOptions& o) {
  SessionFit fit = fit_session(s, o);
  nlohmann::json report = session_report_json(s, fit, o);
  return {std::move(fit), std::move(report)};
}

void expect_same_si_fit(const FitResult& a, const FitResult& b) {
  for (int i = 0; i < kNumFitParameters; ++i) {
    EXPECT_EQ(a.value[static_cast<std::size_t>(i)], b.value[static_cast<std::size_t>(i)])
        << fit_parameter_names()[static_cast<std::size_t>(i)];
    EXPECT_EQ(a.free[static_cast<std::size_t>(i)], b.free[static_cast<std::size_t>(i)])
        << fit_parameter_names()[static_cast<std::size_t>(i)];
  }
  EXPECT_EQ(a.phi_nT2, b.phi_nT2);
}

TEST(PhysicalSession, SIInputsFixTheSameFitAndTheReportGivesSI) {
  const SessionFitOptions base = si_options("", std::nullopt);
  const Session s =
      Session::from_files(kAistSessionDir + "/measurements.csv", kAistSessionDir + "/satellite.tle", base.config);
  const double i1 = 0.03;
  const InertiaInput full = parse_inertia_kg_m2("0.03,0.0337,0.0245", "--inertia-kg-m2");
  const InertiaInput scale = parse_inertia_kg_m2("0.03", "--inertia-kg-m2");
  const auto [lambda, mu] = inertia_ratios_of(full.moments_kg_m2);

  // The whole inertia = lambda, mu fixed at its ratios.
  const SiFitted a = run_si(s, si_options("", full));
  const SiFitted b = run_si(s, si_options(fmt::format("lambda={:.17g},mu={:.17g}", lambda, mu), scale));
  expect_same_si_fit(a.fit.reconstruction.fit, b.fit.reconstruction.fit);
  EXPECT_EQ(a.report["physical"]["I2"]["value"].get<double>(), 0.0337);
  EXPECT_TRUE(a.report["physical"]["I2"]["given"].get<bool>());
  EXPECT_NEAR(b.report["physical"]["I2"]["value"].get<double>(), 0.0337, 1e-15);
  EXPECT_NEAR(b.report["physical"]["I3"]["value"].get<double>(), 0.0245, 1e-15);
  EXPECT_EQ(a.report["options"]["inertia_kg_m2"], nlohmann::json::array({0.03, 0.0337, 0.0245}));
  EXPECT_EQ(b.report["options"]["inertia_kg_m2"], 0.03);
  const std::vector<std::string> fixed = a.report["fixed"].get<std::vector<std::string>>();
  EXPECT_NE(std::find(fixed.begin(), fixed.end(), "lambda"), fixed.end());
  EXPECT_NE(std::find(fixed.begin(), fixed.end(), "mu"), fixed.end());

  // A dipole component in A m² = p in seed units at m / (kDipoleSI I1).
  const double m3_Am2 = 0.0018;
  const SiFitted c = run_si(s, si_options("m3=0.0018", scale));
  const SiFitted d = run_si(s, si_options(fmt::format("p3={:.17g}", m3_Am2 / (seed_units::kDipoleSI * i1)), scale));
  expect_same_si_fit(c.fit.reconstruction.fit, d.fit.reconstruction.fit);
  EXPECT_NEAR(c.report["physical"]["m3"]["value"].get<double>(), m3_Am2, 1e-15);
  EXPECT_EQ(c.report["physical"]["m3"]["sigma"].get<double>(), 0.0);  // fixed
  EXPECT_EQ(c.report["options"]["fix"]["m3"], m3_Am2);                // as the user gave it

  // Free: m_i = 1000 I1 p_i with σ scaled alike; I3 = I1/λ with σ = I1 σ_λ / λ².
  const nlohmann::json& physical = b.report["physical"];
  const SiFitted e = run_si(s, si_options("", scale));
  const nlohmann::json& pe = e.report["physical"];
  const nlohmann::json& params = e.report["parameters"];
  for (int i = 1; i <= 3; ++i) {
    const std::string m = fmt::format("m{}", i), p = fmt::format("p{}", i);
    EXPECT_NEAR(pe[m]["value"].get<double>(), 1e3 * i1 * params[p]["value"].get<double>(), 1e-15) << m;
    EXPECT_NEAR(pe[m]["sigma"].get<double>(), 1e3 * i1 * params[p]["sigma"].get<double>(),
                1e-12 * pe[m]["sigma"].get<double>())
        << m;
    EXPECT_EQ(pe[m]["unit"], "A m^2");
  }
  const double l = params["lambda"]["value"].get<double>(), sl = params["lambda"]["sigma"].get<double>();
  EXPECT_NEAR(pe["I3"]["value"].get<double>(), i1 / l, 1e-15);
  EXPECT_NEAR(pe["I3"]["sigma"].get<double>(), i1 * sl / (l * l), 1e-12 * i1 * sl / (l * l));
  EXPECT_EQ(pe["I1"]["sigma"].get<double>(), 0.0);
  EXPECT_EQ(physical["I2"]["sigma"].get<double>(), 0.0);  // λ, μ fixed: I2 follows exactly
  EXPECT_TRUE(base.config.inertia == std::nullopt);
  EXPECT_TRUE(run_si(s, base).report["physical"].is_null());

  // The report given back as the start reads (the "physical" block is output only).
  const fs::path dir = fs::temp_directory_path() / fmt::format("magrec_physical_{}", ::getpid());
  fs::create_directories(dir);
  SessionFitOptions again = si_options("", scale);
  write_session_outputs(s, e.fit, again, SessionOutputOptions{dir.string(), std::nullopt, "", {}});
  again.initial_path = (dir / "report.json").string();
  const SiFitted f = run_si(s, again);
  EXPECT_NEAR(f.report["physical"]["m1"]["value"].get<double>(), pe["m1"]["value"].get<double>(),
              1e-4 * pe["m1"]["sigma"].get<double>());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace magrec
