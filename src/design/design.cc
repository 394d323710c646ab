#include "design/design.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <memory>
#include <new>
#include <random>
#include <sstream>
#include <stdexcept>

#include <nlopt.hpp>

#include "common/error.h"
#include "common/units.h"
#include "linkage/linkage.h"
#include "sensitivity/actuator.h"

namespace primer::design {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Constraint values are kept finite (NLopt cannot take inf or NaN): |c| <= this.
constexpr double kConstraintCap = 1e6;
// The value of every constraint but the closure of a candidate that was not screened.
constexpr double kFailedConstraint = 1.0;

enum ConstraintIndex : int {
  kClosure = 0,
  kTransmission,
  kLinearity,
  kStroke,
  kForce,
  kLift,
  kThrust,
  kShoulderStroke,
  kFold,
  kCrankTorque,
  kCorrectionTime,
  kGaitDeviation,
  kNumConstraints
};

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

double Cap(double c) {
  if (std::isnan(c)) return kConstraintCap;
  return std::clamp(c, -kConstraintCap, kConstraintCap);
}

bool IsPlantGeometry(std::string_view name) {
  for (std::string_view g : {"P5x", "P5y", "L3a", "L3c", "alpha3", "L7a"}) {
    if (name == g) return true;
  }
  return false;
}

// Peak-to-peak of a series.
double Range(const VectorX& x) { return x.size() == 0 ? 0.0 : x.maxCoeff() - x.minCoeff(); }

// The site-independent figures of a screened design (everything but the sites).
struct NominalFigures {
  double margin = 0.0;
  double min_transmission_deg = 0.0;
  double lift_n = 0.0, thrust_n = 0.0;
  double shoulder_stroke_deg = 0.0, fold_deg = 0.0;
  double peak_crank_torque_nm = 0.0;
  VectorX shoulder, distal;  // rad, per sample (left wing)
};

double MinTransmissionDeg(double margin) {
  return RadiansToDegrees(std::asin(std::sqrt(std::clamp(margin, 0.0, 1.0))));
}

NominalFigures FiguresOf(const sensitivity::SensitivityResult& r, double sharpness) {
  NominalFigures f;
  f.margin = r.closure.margin;
  f.min_transmission_deg = MinTransmissionDeg(f.margin);
  f.lift_n = r.nominal_wrench[sensitivity::kLift];
  f.thrust_n = r.nominal_wrench[sensitivity::kThrust];
  f.shoulder = r.shoulder;
  f.distal = r.distal;
  f.shoulder_stroke_deg = RadiansToDegrees(Range(r.shoulder));
  f.fold_deg = RadiansToDegrees(Range(VectorX(r.distal - r.shoulder)));
  // Crank torque demanded by the wings' joint loads (virtual work: τ δφ + Qᵀ ∂θ/∂φ δφ = 0),
  // ∂θ/∂φ by periodic central differences over the uniform samples; both wings (the right one
  // mirror-equal: its joint loads in the linkage sign are the left's).
  const int n = static_cast<int>(r.shoulder.size());
  int side = r.joint_load[0].rows() == n ? 0 : 1;
  if (r.joint_load[side].rows() != n || n < 3) return f;
  const double dphi = 2.0 * kPi / n;
  VectorX tau(n);
  for (int i = 0; i < n; ++i) {
    const int ip = (i + 1) % n, im = (i + n - 1) % n;
    const double d5 = (r.shoulder[ip] - r.shoulder[im]) / (2.0 * dphi);
    const double d6 = (r.distal[ip] - r.distal[im]) / (2.0 * dphi);
    tau[i] = -2.0 * (r.joint_load[side](i, 0) * d5 + r.joint_load[side](i, 1) * d6);
  }
  f.peak_crank_torque_nm = sensitivity::SmoothPeak(tau, sharpness);
  return f;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Options.

bool DesignSpace::IsValid(std::string* why) const {
  std::string problem;
  std::ostringstream m;
  if (!CheckFields(*this, &problem)) {
    m << "DesignSpace: " << problem;
  }
  // Cross-field rules.
  for (size_t i = 0; i < geometry.size() && m.tellp() == 0; ++i) {
    const GeometryVariable& g = geometry[i];
    if (g.name.empty()) {
      m << "DesignSpace: field 'geometry[" << i << "].name' is empty";
    } else if (!(g.lower < g.upper)) {
      m << "DesignSpace: field 'geometry[" << i << "]' (" << g.name << ") bounds [" << g.lower
        << ", " << g.upper << "], must have lower < upper";
    }
    for (size_t j = 0; j < i && m.tellp() == 0; ++j) {
      if (geometry[j].name == g.name) {
        m << "DesignSpace: geometry variable '" << g.name << "' is listed twice";
      }
    }
  }
  const int ns = static_cast<int>(candidate_sites.size());
  if (m.tellp() == 0) {
    if (ns == 0) {
      m << "DesignSpace: field 'candidate_sites' is empty, must name at least one site";
    } else if (sites_per_wing > ns) {
      m << "DesignSpace: field 'sites_per_wing' = " << sites_per_wing << ", must be at most "
        << ns << " (the number of candidate sites)";
    }
  }
  for (int i = 0; i < ns && m.tellp() == 0; ++i) {
    for (int j = 0; j < i; ++j) {
      if (candidate_sites[j] == candidate_sites[i]) {
        m << "DesignSpace: candidate site '" << candidate_sites[i] << "' is listed twice";
        break;
      }
    }
  }
  if (why != nullptr) *why = m.str();
  return m.tellp() == 0;
}

bool DesignOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!CheckFields(*this, &problem)) {
    if (why != nullptr) *why = "DesignOptions: " + problem;
    return false;
  }
  // Cross-field rules.
  std::string m;
  if (stroke_samples != 0 && stroke_samples < 16) {
    m = "DesignOptions: field 'stroke_samples': must be 0 or >= 16, got " +
        std::to_string(stroke_samples);
  } else if (actuator.empty()) {
    m = "DesignOptions: field 'actuator' is empty, must name a class";
  }
  if (why != nullptr) *why = m;
  return m.empty();
}

const std::vector<std::string>& ConstraintNames() {
  static const std::vector<std::string> kNames = {
      "closure", "transmission", "linearity",       "stroke", "force",
      "lift",    "thrust",       "shoulder_stroke", "fold",   "crank_torque",
      "correction_time", "gait_deviation"};
  return kNames;
}

// ---------------------------------------------------------------------------------------------
// DesignProblem.

struct DesignProblem::Impl {
  DesignSpace space;
  DesignOptions options;
  std::unique_ptr<plant::PlantModel> plant;
  std::unique_ptr<sensitivity::SensitivityModel> model;
  sensitivity::SensitivityOptions screening;
  std::vector<int> geometry_parameter;  // per geometry variable
  std::vector<int> site_parameter;      // per candidate site
  NominalFigures baseline;
  double weight_n = 1.0;
  double theta_req_deg = 0.0;
  double site_half_range_m = 0.0;
};

DesignProblem::DesignProblem(const plant::PlantParameters& plant, const DesignSpace& space,
                             const DesignOptions& options)
    : impl_(new Impl) {
  std::unique_ptr<Impl> guard(impl_);
  std::string why;
  PRIMER_THROW_UNLESS(space.IsValid(&why), why);
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  Impl& im = *impl_;
  im.space = space;
  im.options = options;
  im.plant = std::make_unique<plant::PlantModel>(plant);
  im.model = std::make_unique<sensitivity::SensitivityModel>(*im.plant);
  const linkage::Mechanism& mech = im.plant->linkage().mechanism();
  auto known = [&]() {
    std::string k;
    for (const linkage::Parameter& p : mech.parameters) k += (k.empty() ? "" : ", ") + p.name;
    return k;
  };
  for (const GeometryVariable& g : space.geometry) {
    const int i = mech.ParameterIndex(g.name);
    PRIMER_THROW_UNLESS(i >= 0, "DesignSpace: geometry variable '", g.name,
                        "' is not a parameter of mechanism '", mech.name, "' (known: ", known(), ")");
    PRIMER_THROW_UNLESS(!IsPlantGeometry(g.name), "DesignSpace: geometry variable '", g.name,
                        "' is geometry the plant holds fixed (P5x, P5y, L3a, L3c, alpha3, L7a); "
                        "the screening's segment geometry would not follow it");
    im.geometry_parameter.push_back(i);
  }
  for (const std::string& s : space.candidate_sites) {
    const int i = mech.ParameterIndex(s);
    PRIMER_THROW_UNLESS(i >= 0, "DesignSpace: candidate site '", s,
                        "' is not a parameter of mechanism '", mech.name, "' (known: ", known(), ")");
    PRIMER_THROW_UNLESS(!IsPlantGeometry(s), "DesignSpace: candidate site '", s,
                        "' is geometry the plant holds fixed (P5x, P5y, L3a, L3c, alpha3, L7a)");
    PRIMER_THROW_UNLESS(mech.parameters[i].dimension == linkage::Dimension::kLength,
                        "DesignSpace: candidate site '", s,
                        "' is an angle; the plant's primers are lengths");
    PRIMER_THROW_UNLESS(std::find(im.geometry_parameter.begin(), im.geometry_parameter.end(), i) ==
                            im.geometry_parameter.end(),
                        "DesignSpace: '", s, "' is both a candidate site and a geometry variable");
    im.site_parameter.push_back(i);
  }
  im.screening.num_samples = options.num_samples;
  im.screening.stroke_samples = options.stroke_samples;
  im.screening.roll_rate_to_stop_radps = options.roll_rate_to_stop_radps;
  im.screening.requirement_nm = options.requirement_nm;
  im.screening.peak_sharpness = options.peak_sharpness;
  im.screening.linearity_tolerance = options.linearity_tolerance;
  im.screening.actuator = sensitivity::LoadActuator(options.actuator);
  im.screening.at_stroke = true;
  im.screening.large_signal_points = 0;
  im.screening.keep_series = false;
  // The actuator's travel centred on the nominal length (0.5 stroke each way): a primer of
  // the class cannot move further than its stroke in all.
  im.site_half_range_m = space.site_half_range_mm > 0.0
                             ? MillimetresToMetres(space.site_half_range_mm)
                             : 0.5 * im.screening.actuator.stroke_m;
  im.weight_n = im.plant->total_mass_kg() * std::max(plant.gravity_mps2, 1e-9);

  // The baseline's site-independent figures and its requirement (fixed from here on).
  sensitivity::SensitivityResult r;
  const sensitivity::SensitivitySummary s = sensitivity::ScreenSitesAt(
      *im.model, im.plant->linkage().nominal_parameters(),
      {sensitivity::PrimerSite{im.site_parameter[0], sensitivity::Side::kLeft}}, im.screening, &r);
  PRIMER_THROW_UNLESS(s.IsUsable(), "DesignProblem: the baseline mechanism cannot be screened: ",
                      s.message);
  im.screening.requirement_nm = r.requirement.roll_moment_nm;
  im.baseline = FiguresOf(r, options.peak_sharpness);
  im.theta_req_deg = options.min_transmission_deg > 0.0 ? options.min_transmission_deg
                                                         : im.baseline.min_transmission_deg;
  PRIMER_THROW_UNLESS(im.baseline.margin > 0.0 && im.baseline.peak_crank_torque_nm > 0.0,
                      "DesignProblem: the baseline's closure margin (", im.baseline.margin,
                      ") and peak crank torque (", im.baseline.peak_crank_torque_nm,
                      " N·m) must be > 0 to scale the constraints");
  guard.release();
}

DesignProblem::~DesignProblem() { delete impl_; }

const DesignSpace& DesignProblem::space() const { return impl_->space; }
const DesignOptions& DesignProblem::options() const { return impl_->options; }
const plant::PlantModel& DesignProblem::baseline_plant() const { return *impl_->plant; }
const sensitivity::SensitivityOptions& DesignProblem::screening_options() const {
  return impl_->screening;
}
int DesignProblem::num_variables() const { return static_cast<int>(impl_->space.geometry.size()); }
int DesignProblem::num_constraints() const { return kNumConstraints; }

std::vector<double> DesignProblem::BaselineGeometry() const {
  std::vector<double> g;
  const linkage::Mechanism& mech = impl_->plant->linkage().mechanism();
  for (int i : impl_->geometry_parameter) {
    g.push_back(mech.parameters[i].ToFileUnit(mech.parameters[i].value));
  }
  return g;
}

namespace {
// Every sorted k-subset of {0..m-1}, lexicographic.
std::vector<std::vector<int>> Combinations(int m, int k) {
  std::vector<std::vector<int>> out;
  std::vector<int> c(k);
  for (int i = 0; i < k; ++i) c[i] = i;
  while (true) {
    out.push_back(c);
    int i = k - 1;
    while (i >= 0 && c[i] == m - k + i) --i;
    if (i < 0) break;
    ++c[i];
    for (int j = i + 1; j < k; ++j) c[j] = c[j - 1] + 1;
  }
  return out;
}
}  // namespace

std::vector<std::vector<int>> DesignProblem::SiteChoices() const {
  const int m = static_cast<int>(impl_->space.candidate_sites.size());
  const int k = impl_->space.sites_per_wing;
  const std::vector<std::vector<int>> one = Combinations(m, k);
  if (impl_->space.mirrored) return one;
  std::vector<std::vector<int>> out;
  for (const auto& l : one) {
    for (const auto& r : one) {
      std::vector<int> c = l;
      c.insert(c.end(), r.begin(), r.end());
      out.push_back(std::move(c));
    }
  }
  return out;
}

Evaluation DesignProblem::Baseline(const std::vector<int>& sites) const {
  return Evaluate(Candidate{BaselineGeometry(), sites});
}

SearchBox DesignProblem::Box(const std::vector<int>& sites) const {
  SearchBox box;
  const int n = num_variables();
  box.lower.resize(n);
  box.upper.resize(n);
  box.start.resize(n);
  const std::vector<double> g0 = BaselineGeometry();
  for (int i = 0; i < n; ++i) {
    const GeometryVariable& g = impl_->space.geometry[i];
    box.names.push_back(g.name);
    box.lower[i] = g.lower;
    box.upper[i] = g.upper;
    box.start[i] = std::clamp(g0[i], g.lower, g.upper);
  }
  box.num_constraints = kNumConstraints;
  const Evaluation base = Baseline(sites);
  box.objective_scale =
      (std::isfinite(base.objective) && base.objective > 0.0) ? base.objective : 1.0;
  return box;
}

std::vector<std::string> DesignProblem::SiteNames(const std::vector<int>& sites) const {
  std::vector<std::string> names;
  for (int s : sites) names.push_back(impl_->space.candidate_sites.at(s));
  return names;
}

namespace {
void CheckCandidate(const DesignSpace& space, const Candidate& c) {
  PRIMER_THROW_UNLESS(c.geometry.size() == space.geometry.size(), "Candidate: geometry has ",
                      c.geometry.size(), " values, must have ", space.geometry.size(),
                      " (one per geometry variable)");
  const int k = space.sites_per_wing;
  const int expected = space.mirrored ? k : 2 * k;
  PRIMER_THROW_UNLESS(static_cast<int>(c.sites.size()) == expected, "Candidate: ", c.sites.size(),
                      " sites, must be ", expected, space.mirrored ? " (mirrored: k)" : " (independent: 2k)");
  const int m = static_cast<int>(space.candidate_sites.size());
  for (size_t i = 0; i < c.sites.size(); ++i) {
    PRIMER_THROW_UNLESS(c.sites[i] >= 0 && c.sites[i] < m, "Candidate: site index ", c.sites[i],
                        " out of range [0, ", m, ")");
    if (i % k != 0) {
      PRIMER_THROW_UNLESS(c.sites[i] > c.sites[i - 1],
                          "Candidate: sites must be sorted and distinct per wing (", c.sites[i - 1],
                          " then ", c.sites[i], ")");
    }
  }
}
}  // namespace

Evaluation DesignProblem::Evaluate(const Candidate& candidate) const {
  const auto t0 = std::chrono::steady_clock::now();
  const Impl& im = *impl_;
  CheckCandidate(im.space, candidate);
  Evaluation e;
  e.candidate = candidate;
  e.objective = kInf;
  e.constraints.assign(kNumConstraints, kFailedConstraint);
  e.requirement_nm = im.screening.requirement_nm;
  const linkage::Mechanism& mech = im.plant->linkage().mechanism();
  VectorX p = im.plant->linkage().nominal_parameters();
  for (size_t i = 0; i < candidate.geometry.size(); ++i) {
    const double v = candidate.geometry[i];
    if (!std::isfinite(v)) {
      e.status = Termination::kNumericalFailure;
      e.reason = "geometry " + im.space.geometry[i].name + " is not finite";
      e.time_s = Seconds(t0);
      return e;
    }
    const linkage::Parameter& par = mech.parameters[im.geometry_parameter[i]];
    p[im.geometry_parameter[i]] = par.FromFileUnit(v);
  }
  const int k = im.space.sites_per_wing;
  std::vector<sensitivity::PrimerSite> sites;
  for (size_t i = 0; i < candidate.sites.size(); ++i) {
    const sensitivity::Side side = (im.space.mirrored || static_cast<int>(i) < k)
                                       ? sensitivity::Side::kLeft
                                       : sensitivity::Side::kRight;
    sites.push_back({im.site_parameter[candidate.sites[i]], side});
  }
  sensitivity::SensitivityResult r;
  sensitivity::SensitivitySummary summary;
  try {
    summary = sensitivity::ScreenSitesAt(*im.model, p, sites, im.screening, &r);
  } catch (const std::exception& ex) {
    e.status = Termination::kNumericalFailure;
    e.reason = std::string("the screening failed: ") + ex.what();
    e.time_s = Seconds(t0);
    return e;
  }
  e.closure_margin = r.closure.margin;
  e.min_transmission_deg = MinTransmissionDeg(r.closure.margin);
  e.constraints[kClosure] = Cap(-r.closure.margin / im.baseline.margin);
  if (!summary.IsUsable()) {
    e.status = summary.termination == Termination::kNotRun ? Termination::kNumericalFailure
                                                          : summary.termination;
    e.reason = "cannot close: " + summary.message;
    e.time_s = Seconds(t0);
    return e;
  }
  const NominalFigures f = FiguresOf(r, im.options.peak_sharpness);
  e.lift_n = f.lift_n;
  e.thrust_n = f.thrust_n;
  e.shoulder_stroke_deg = f.shoulder_stroke_deg;
  e.fold_deg = f.fold_deg;
  e.peak_crank_torque_nm = f.peak_crank_torque_nm;

  const double rated = im.screening.actuator.rated_force_n;
  double max_lin = -kInf, max_stroke = -kInf, max_force = 0.0, sum_w = 0.0, sum_a = 0.0;
  double max_stroke_needed_mm = 0.0;
  for (const sensitivity::SiteSensitivity& s : r.sites) {
    SiteFigures sf;
    sf.name = s.name;
    sf.side = s.site.side;
    sf.work_j = s.work_j;
    sf.authority_nm_per_mm = s.authority_nm_per_unit;
    sf.roll_per_mm = s.wrench_per_unit[sensitivity::kRoll];
    sf.stroke_needed_mm = s.stroke_needed;
    sf.stroke_available_mm = s.stroke_available;
    sf.peak_force_n = s.peak_force_n;
    sf.linearity = s.linearity;
    sf.feasible = s.feasible;
    sf.verdict = s.verdict;
    e.sites.push_back(sf);
    // NaN linearity (a state not reached) counts as violated.
    max_lin = std::max(max_lin, std::isnan(s.linearity) ? kInf : s.linearity);
    max_stroke = std::max(max_stroke, s.stroke_needed / s.stroke_available);
    max_stroke_needed_mm = std::max(max_stroke_needed_mm, s.stroke_needed);
    max_force = std::max(max_force, s.peak_force_n);
    sum_w += s.work_j;
    sum_a += s.authority_nm_per_unit;
  }
  const int nsites = static_cast<int>(r.sites.size());
  e.objective = sum_w / nsites;
  e.figures.authority_nm_per_mm = sum_a;
  e.figures.peak_force_n = max_force;
  {
    double sum2 = 0.0;
    const int n = static_cast<int>(f.shoulder.size());
    for (int i = 0; i < n; ++i) {
      const double a = f.shoulder[i] - im.baseline.shoulder[i];
      const double b = f.distal[i] - im.baseline.distal[i];
      sum2 += a * a + b * b;
    }
    e.figures.gait_deviation_deg = RadiansToDegrees(std::sqrt(sum2 / std::max(n, 1)));
  }
  const NominalFigures& b = im.baseline;
  e.constraints[kTransmission] = Cap((im.theta_req_deg - e.min_transmission_deg) / im.theta_req_deg);
  e.constraints[kLinearity] = Cap(max_lin / im.options.linearity_tolerance - 1.0);
  e.constraints[kStroke] = Cap(max_stroke - 1.0);
  e.constraints[kForce] = Cap(max_force / rated - 1.0);
  e.constraints[kLift] = Cap((b.lift_n - f.lift_n) / im.weight_n - im.options.lift_tolerance);
  e.constraints[kThrust] = Cap((b.thrust_n - f.thrust_n) / im.weight_n - im.options.thrust_tolerance);
  const double tol = im.options.gait_tolerance_deg;
  e.constraints[kShoulderStroke] =
      Cap(std::pow((f.shoulder_stroke_deg - b.shoulder_stroke_deg) / tol, 2) - 1.0);
  e.constraints[kFold] = Cap(std::pow((f.fold_deg - b.fold_deg) / tol, 2) - 1.0);
  e.constraints[kCrankTorque] = Cap(f.peak_crank_torque_nm / b.peak_crank_torque_nm - 1.0 -
                                    im.options.crank_torque_tolerance);
  if (im.options.max_correction_wingbeats > 0.0) {
    const double speed_mmps = MetresToMillimetres(im.screening.actuator.max_speed_mps);
    // Each of the n sites moves its share s_i / n of the correction (the objective's sharing).
    const double wingbeats = max_stroke_needed_mm / nsites / speed_mmps *
                             im.plant->parameters().flapping_frequency_hz;
    e.constraints[kCorrectionTime] = Cap(wingbeats / im.options.max_correction_wingbeats - 1.0);
  } else {
    e.constraints[kCorrectionTime] = -1.0;
  }
  const double gait_rms_tol = im.options.gait_deviation_tolerance_deg;
  e.constraints[kGaitDeviation] =
      gait_rms_tol > 0.0 ? Cap(e.figures.gait_deviation_deg / gait_rms_tol - 1.0) : -1.0;
  e.status = Termination::kConverged;
  if (std::isnan(e.objective)) {
    e.status = Termination::kNumericalFailure;
    e.reason = "a non-finite work per correction";
    e.objective = kInf;
  } else if (!std::isfinite(e.objective)) {
    e.reason = "a chosen site has no roll authority (W is infinite)";
  } else if (!std::isfinite(e.peak_crank_torque_nm) || !std::isfinite(e.lift_n)) {
    e.status = Termination::kNumericalFailure;
    e.reason = "a non-finite figure (lift or crank torque)";
    e.objective = kInf;
  }
  e.feasible = e.status == Termination::kConverged && std::isfinite(e.objective) &&
               std::all_of(e.constraints.begin(), e.constraints.end(),
                           [](double c) { return c <= 0.0; });
  e.time_s = Seconds(t0);
  return e;
}

BuiltMechanism DesignProblem::BuildMechanism(const Candidate& candidate) const {
  const Impl& im = *impl_;
  CheckCandidate(im.space, candidate);
  BuiltMechanism out;
  out.mechanism = im.plant->linkage().mechanism();
  linkage::Mechanism& mech = out.mechanism;
  for (size_t i = 0; i < candidate.geometry.size(); ++i) {
    linkage::Parameter& par = mech.parameters[im.geometry_parameter[i]];
    if (!std::isfinite(candidate.geometry[i])) {
      out.status = Termination::kInfeasible;
      out.reason = "geometry " + par.name + " is not finite";
      return out;
    }
    par.value = par.FromFileUnit(candidate.geometry[i]);
  }
  for (int s : candidate.sites) {
    linkage::Parameter& par = mech.parameters[im.site_parameter[s]];
    if (!par.has_primer()) {
      par.primer_min = par.value - im.site_half_range_m;
      par.primer_max = par.value + im.site_half_range_m;
    }
  }
  try {
    const linkage::Linkage check(mech, im.plant->linkage().options());
    (void)check;
  } catch (const Error& ex) {
    out.status = Termination::kInfeasible;
    out.reason = std::string("the mechanism cannot be built: ") + ex.what();
    return out;
  }
  out.status = Termination::kConverged;
  return out;
}

plant::PlantParameters DesignProblem::BuildPlantParameters(const Candidate& candidate) const {
  BuiltMechanism m = BuildMechanism(candidate);
  PRIMER_THROW_UNLESS(m.status == Termination::kConverged, "BuildPlantParameters: ", m.reason);
  plant::PlantParameters par = impl_->plant->parameters();
  par.mechanism = std::move(m.mechanism);
  // The primers fly the actuator class the candidate was screened for (its speed limit), not
  // the plant file's generic actuator.
  par.primer_rate_limit_mps = impl_->screening.actuator.max_speed_mps;
  par.primer_sites.clear();
  for (int s : candidate.sites) {
    const std::string& name = impl_->space.candidate_sites[s];
    if (std::find(par.primer_sites.begin(), par.primer_sites.end(), name) ==
        par.primer_sites.end()) {
      par.primer_sites.push_back(name);
    }
  }
  return par;
}

BuiltPlant DesignProblem::BuildPlant(const Candidate& candidate) const {
  BuiltPlant out;
  const BuiltMechanism m = BuildMechanism(candidate);  // throws only for a malformed candidate
  if (m.status != Termination::kConverged) {
    out.status = m.status;
    out.reason = m.reason;
    return out;
  }
  try {
    out.model = std::make_shared<const plant::PlantModel>(BuildPlantParameters(candidate));
  } catch (const std::exception& ex) {
    out.status = Termination::kInfeasible;
    out.reason = std::string("the plant cannot be built: ") + ex.what();
    return out;
  }
  out.status = Termination::kConverged;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Algorithms and result codes.

namespace {
struct AlgorithmEntry {
  Algorithm algorithm;
  const char* name;
  nlopt::algorithm nlopt;
  bool constraints;
  bool gradient;
};
constexpr AlgorithmEntry kAlgorithms[] = {
    {Algorithm::kGnIsres, "GN_ISRES", nlopt::GN_ISRES, true, false},
    {Algorithm::kGnDirectL, "GN_DIRECT_L", nlopt::GN_DIRECT_L, false, false},
    {Algorithm::kGnCrs2Lm, "GN_CRS2_LM", nlopt::GN_CRS2_LM, false, false},
    {Algorithm::kGMlslLds, "G_MLSL_LDS", nlopt::G_MLSL_LDS, false, false},
    {Algorithm::kLdSlsqp, "LD_SLSQP", nlopt::LD_SLSQP, true, true},
    {Algorithm::kLdCcsaq, "LD_CCSAQ", nlopt::LD_CCSAQ, true, true},
    {Algorithm::kLdMma, "LD_MMA", nlopt::LD_MMA, true, true},
    {Algorithm::kLnCobyla, "LN_COBYLA", nlopt::LN_COBYLA, true, false},
    {Algorithm::kLnBobyqa, "LN_BOBYQA", nlopt::LN_BOBYQA, false, false},
};
const AlgorithmEntry& Entry(Algorithm a) {
  for (const AlgorithmEntry& e : kAlgorithms) {
    if (e.algorithm == a) return e;
  }
  PRIMER_THROW("design: unknown algorithm ", static_cast<int>(a));
}
}  // namespace

std::string_view ToString(Algorithm algorithm) { return Entry(algorithm).name; }

Algorithm AlgorithmFromString(std::string_view text) {
  std::string valid;
  for (const AlgorithmEntry& e : kAlgorithms) {
    if (text == e.name) return e.algorithm;
    valid += (valid.empty() ? "" : ", ") + std::string(e.name);
  }
  PRIMER_THROW("unknown algorithm '", text, "' (valid: ", valid, ")");
}

bool TakesConstraints(Algorithm algorithm) { return Entry(algorithm).constraints; }
bool UsesGradient(Algorithm algorithm) { return Entry(algorithm).gradient; }

bool OptimizerOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!CheckFields(*this, &problem)) {
    if (why != nullptr) *why = "OptimizerOptions: " + problem;
    return false;
  }
  // Cross-field rule: MLSL's local optimizer must be a local one.
  std::string m;
  if (local_algorithm == Algorithm::kGnIsres || local_algorithm == Algorithm::kGnDirectL ||
      local_algorithm == Algorithm::kGnCrs2Lm || local_algorithm == Algorithm::kGMlslLds) {
    m = "OptimizerOptions: field 'local_algorithm' = " + std::string(ToString(local_algorithm)) +
        ", must be a local one (LD_* or LN_*)";
  }
  if (why != nullptr) *why = m;
  return m.empty();
}

std::string NloptResultName(int code) {
  switch (code) {
    case NLOPT_SUCCESS: return "NLOPT_SUCCESS";
    case NLOPT_STOPVAL_REACHED: return "NLOPT_STOPVAL_REACHED";
    case NLOPT_FTOL_REACHED: return "NLOPT_FTOL_REACHED";
    case NLOPT_XTOL_REACHED: return "NLOPT_XTOL_REACHED";
    case NLOPT_MAXEVAL_REACHED: return "NLOPT_MAXEVAL_REACHED";
    case NLOPT_MAXTIME_REACHED: return "NLOPT_MAXTIME_REACHED";
    case NLOPT_FAILURE: return "NLOPT_FAILURE";
    case NLOPT_INVALID_ARGS: return "NLOPT_INVALID_ARGS";
    case NLOPT_OUT_OF_MEMORY: return "NLOPT_OUT_OF_MEMORY";
    case NLOPT_ROUNDOFF_LIMITED: return "NLOPT_ROUNDOFF_LIMITED";
    case NLOPT_FORCED_STOP: return "NLOPT_FORCED_STOP";
    default: return "NLOPT_UNKNOWN(" + std::to_string(code) + ")";
  }
}

Termination MapNloptResult(int code, bool best_feasible) {
  switch (code) {
    case NLOPT_SUCCESS:
    case NLOPT_STOPVAL_REACHED:
    case NLOPT_FTOL_REACHED:
    case NLOPT_XTOL_REACHED:
      return best_feasible ? Termination::kConverged : Termination::kInfeasible;
    case NLOPT_MAXEVAL_REACHED:
    case NLOPT_MAXTIME_REACHED:
    case NLOPT_FORCED_STOP:
      return best_feasible ? Termination::kIterationLimit : Termination::kInfeasible;
    case NLOPT_ROUNDOFF_LIMITED:
      return Termination::kNoProgress;
    default:
      return Termination::kNumericalFailure;
  }
}

// ---------------------------------------------------------------------------------------------
// The driver.

std::string OptimizerRun::BriefReport() const {
  std::ostringstream o;
  o << "start " << start_index << ": " << primer::ToString(termination) << " (" << backend_status
    << ") after " << evaluations << " evaluations";
  if (best_index >= 0) {
    o << ", best W = " << best.objective << " J at evaluation " << best_index;
  } else {
    o << ", no feasible design";
  }
  if (!message.empty()) o << "; " << message;
  return o.str();
}

namespace {
// Uniform in [0, 1) from 53 bits (the same on every platform, unlike the standard distributions).
double Unit(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

void CheckBox(const SearchBox& box) {
  const int n = static_cast<int>(box.lower.size());
  PRIMER_THROW_UNLESS(box.upper.size() == n && box.start.size() == n,
                      "SearchBox: lower, upper and start must have the same size");
  PRIMER_THROW_UNLESS(box.names.empty() || static_cast<int>(box.names.size()) == n,
                      "SearchBox: names has ", box.names.size(), " entries, must be ", n);
  for (int i = 0; i < n; ++i) {
    PRIMER_THROW_UNLESS(std::isfinite(box.lower[i]) && std::isfinite(box.upper[i]) &&
                            box.lower[i] < box.upper[i],
                        "SearchBox: variable ", i, " bounds [", box.lower[i], ", ", box.upper[i],
                        "], must be finite with lower < upper");
    PRIMER_THROW_UNLESS(box.start[i] >= box.lower[i] && box.start[i] <= box.upper[i],
                        "SearchBox: start[", i, "] = ", box.start[i], " is outside its bounds");
  }
  PRIMER_THROW_UNLESS(box.num_constraints >= 0, "SearchBox: num_constraints = ",
                      box.num_constraints, ", must be >= 0");
  PRIMER_THROW_UNLESS(box.objective_scale > 0.0 && std::isfinite(box.objective_scale),
                      "SearchBox: objective_scale = ", box.objective_scale, ", must be > 0");
}

// Thrown inside NLopt's callbacks to stop it at the evaluation budget or on a hook exception.
struct StopRequest {};

class Driver {
 public:
  Driver(const SearchBox& box, const std::vector<int>& sites, const OptimizerOptions& options,
         const EvaluateFunction& evaluate, OptimizerRun* run)
      : box_(box), sites_(sites), options_(options), evaluate_(evaluate), run_(run),
        n_(static_cast<int>(box.lower.size())), m_(box.num_constraints) {}

  // One hook call at u (unit box, size n): records and returns the evaluation.
  const Evaluation& Call(const std::vector<double>& u) {
    if (run_->evaluations >= options_.max_evaluations) {
      budget_hit_ = true;
      throw nlopt::forced_stop();
    }
    Candidate c;
    c.sites = sites_;
    c.geometry.resize(n_);
    for (int i = 0; i < n_; ++i) {
      c.geometry[i] = box_.lower[i] + std::clamp(u[i], 0.0, 1.0) * (box_.upper[i] - box_.lower[i]);
    }
    const int index = run_->evaluations;
    Evaluation e;
    try {
      e = evaluate_(c, index);
    } catch (const nlopt::roundoff_limited&) {
      throw;  // NLopt's own outcome (an objective may signal it): kNoProgress
    } catch (...) {
      hook_error_ = std::current_exception();
      throw nlopt::forced_stop();
    }
    ++run_->evaluations;
    const bool ok = e.status == Termination::kConverged && std::isfinite(e.objective);
    run_->history.push_back(ok ? e.objective : kInf);
    run_->history_feasible.push_back(e.feasible);
    if (static_cast<int>(e.constraints.size()) != m_) {
      // A hook that breaks the contract is a bug in the caller: stop and report it.
      hook_error_ = std::make_exception_ptr(
          Error("RunOptimizer: evaluation " + std::to_string(index) + " has " +
                std::to_string(e.constraints.size()) + " constraint values, expected " +
                std::to_string(m_)));
      throw nlopt::forced_stop();
    }
    const bool feasible = Feasible(e);
    run_->history_feasible.back() = feasible;
    if (feasible && (run_->best_index < 0 || e.objective < run_->best.objective)) {
      run_->best_index = index;
      run_->best = e;
    } else if (run_->best_index < 0 && ViolationOf(e) < least_violation_) {
      least_violation_ = ViolationOf(e);
      run_->best = e;
    }
    cache_.push_back({u, std::move(e)});
    if (cache_.size() > 4 * static_cast<size_t>(n_) + 4) cache_.erase(cache_.begin());
    return cache_.back().second;
  }

  // The evaluation at u, from the cache if u was evaluated lately.
  const Evaluation& At(const std::vector<double>& u) {
    for (auto it = cache_.rbegin(); it != cache_.rend(); ++it) {
      if (it->first == u) return it->second;
    }
    return Call(u);
  }

  // The driver's own judgement (OptimizerOptions::constraint_tolerance), not the hook's flag.
  bool Feasible(const Evaluation& e) const {
    if (e.status != Termination::kConverged || !std::isfinite(e.objective)) return false;
    for (double c : e.constraints) {
      if (!(c <= options_.constraint_tolerance)) return false;
    }
    return true;
  }

  static double ViolationOf(const Evaluation& e) {
    double v = 0.0;
    for (double c : e.constraints) v += std::max(0.0, c) * std::max(0.0, c);
    return e.status == Termination::kConverged ? v : v + 1e12;
  }

  // The scalar NLopt minimizes from one evaluation.
  double Objective(const Evaluation& e) const {
    const bool ok = e.status == Termination::kConverged && std::isfinite(e.objective);
    double f = ok ? e.objective / box_.objective_scale : options_.failure_objective;
    if (!TakesConstraints(options_.algorithm)) {
      double pen = 0.0;
      for (double c : e.constraints) {
        const double v = std::max(0.0, c);
        pen += v * v;
      }
      f += options_.penalty_weight * pen;
    }
    return f;
  }

  // Central differences of the objective and the constraints in u (file comment).
  void Gradients(const std::vector<double>& u, double* grad_f, double* grad_c) {
    const double h = options_.gradient_step;
    for (int i = 0; i < n_; ++i) {
      std::vector<double> up = u, um = u;
      up[i] = std::min(1.0, u[i] + h);
      um[i] = std::max(0.0, u[i] - h);
      const double du = up[i] - um[i];
      const Evaluation ep = At(up);
      const Evaluation em = At(um);
      if (grad_f != nullptr) grad_f[i] = (Objective(ep) - Objective(em)) / du;
      if (grad_c != nullptr) {
        for (int j = 0; j < m_; ++j) {
          grad_c[j * n_ + i] = (ep.constraints[j] - em.constraints[j]) / du;
        }
      }
    }
  }

  double F(const std::vector<double>& u, std::vector<double>& grad) {
    const Evaluation e = At(u);
    if (!grad.empty()) Gradients(u, grad.data(), nullptr);
    return Objective(e);
  }

  void C(unsigned m, double* result, unsigned n, const double* x, double* grad) {
    const std::vector<double> u(x, x + n);
    const Evaluation e = At(u);
    for (unsigned j = 0; j < m; ++j) result[j] = e.constraints[j];
    if (grad != nullptr) Gradients(u, nullptr, grad);
  }

  bool budget_hit() const { return budget_hit_; }
  std::exception_ptr hook_error() const { return hook_error_; }

 private:
  const SearchBox& box_;
  const std::vector<int>& sites_;
  const OptimizerOptions& options_;
  const EvaluateFunction& evaluate_;
  OptimizerRun* run_;
  int n_, m_;
  bool budget_hit_ = false;
  std::exception_ptr hook_error_;
  double least_violation_ = kInf;
  std::vector<std::pair<std::vector<double>, Evaluation>> cache_;
};

double ObjectiveThunk(const std::vector<double>& x, std::vector<double>& grad, void* data) {
  return static_cast<Driver*>(data)->F(x, grad);
}
void ConstraintThunk(unsigned m, double* result, unsigned n, const double* x, double* grad,
                     void* data) {
  static_cast<Driver*>(data)->C(m, result, n, x, grad);
}

void Configure(nlopt::opt* opt, const OptimizerOptions& o, int max_eval) {
  opt->set_lower_bounds(0.0);
  opt->set_upper_bounds(1.0);
  opt->set_ftol_rel(o.relative_f_tolerance);
  opt->set_xtol_rel(o.relative_x_tolerance);
  opt->set_maxeval(max_eval);
}
}  // namespace

VectorX StartPoint(const SearchBox& box, long long seed, int start_index) {
  CheckBox(box);
  PRIMER_THROW_UNLESS(start_index >= 0, "StartPoint: start_index = ", start_index, ", must be >= 0");
  if (start_index == 0) return box.start;
  // One stream per (seed, start): splitmix-style mixing so nearby seeds give unrelated points.
  std::uint64_t z = static_cast<std::uint64_t>(seed) * 0x9E3779B97F4A7C15ULL +
                    static_cast<std::uint64_t>(start_index);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  std::mt19937_64 rng(z);
  VectorX x(box.lower.size());
  for (int i = 0; i < x.size(); ++i) x[i] = box.lower[i] + Unit(rng) * (box.upper[i] - box.lower[i]);
  return x;
}

OptimizerRun RunOptimizer(const SearchBox& box, const std::vector<int>& sites,
                          const OptimizerOptions& options, int start_index,
                          const EvaluateFunction& evaluate) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  CheckBox(box);
  PRIMER_THROW_UNLESS(start_index >= 0, "RunOptimizer: start_index = ", start_index,
                      ", must be >= 0");
  PRIMER_THROW_UNLESS(static_cast<bool>(evaluate), "RunOptimizer: evaluate is empty");
  OptimizerRun run;
  run.start_index = start_index;
  run.sites = sites;
  const int n = static_cast<int>(box.lower.size());
  const VectorX x0 = StartPoint(box, options.seed, start_index);
  run.start.assign(x0.data(), x0.data() + n);
  std::vector<double> u(n);
  for (int i = 0; i < n; ++i) u[i] = (x0[i] - box.lower[i]) / (box.upper[i] - box.lower[i]);
  Driver driver(box, sites, options, evaluate, &run);

  if (n == 0) {
    try {
      driver.Call(u);
    } catch (const nlopt::forced_stop&) {
      if (driver.hook_error()) std::rethrow_exception(driver.hook_error());
    }
    run.backend_status = "no variables: one evaluation";
    run.termination = run.best_index >= 0 ? Termination::kConverged : Termination::kInfeasible;
    run.wall_time_s = Seconds(t0);
    return run;
  }

  const AlgorithmEntry& a = Entry(options.algorithm);
  nlopt::opt opt(a.nlopt, n);
  Configure(&opt, options, options.max_evaluations);
  std::unique_ptr<nlopt::opt> local;
  if (options.algorithm == Algorithm::kGMlslLds) {
    local = std::make_unique<nlopt::opt>(Entry(options.local_algorithm).nlopt, n);
    Configure(local.get(), options, options.local_max_evaluations);
    opt.set_local_optimizer(*local);
  }
  opt.set_min_objective(ObjectiveThunk, &driver);
  if (a.constraints && box.num_constraints > 0) {
    opt.add_inequality_mconstraint(
        ConstraintThunk, &driver,
        std::vector<double>(box.num_constraints, options.constraint_tolerance));
  }
  // NLopt's generator is thread-local in Debian's libnlopt (file comment): seed it here, on the
  // thread that runs this start.
  nlopt::srand(static_cast<unsigned long>(options.seed) + static_cast<unsigned long>(start_index));
  int code = NLOPT_FAILURE;
  double fmin = 0.0;
  try {
    code = opt.optimize(u, fmin);
  } catch (const nlopt::roundoff_limited&) {
    code = NLOPT_ROUNDOFF_LIMITED;
  } catch (const nlopt::forced_stop&) {
    if (driver.hook_error()) std::rethrow_exception(driver.hook_error());
    code = NLOPT_FORCED_STOP;
    run.message = "stopped at max_evaluations = " + std::to_string(options.max_evaluations) +
                  " hook calls";
  } catch (const std::invalid_argument& ex) {
    code = NLOPT_INVALID_ARGS;
    run.message = ex.what();
  } catch (const std::bad_alloc&) {
    code = NLOPT_OUT_OF_MEMORY;
  } catch (const std::runtime_error& ex) {
    code = NLOPT_FAILURE;
    run.message = ex.what();
  }
  if (driver.hook_error()) std::rethrow_exception(driver.hook_error());
  run.backend_status = NloptResultName(code);
  run.termination = MapNloptResult(code, run.best_index >= 0);
  run.wall_time_s = Seconds(t0);
  return run;
}

OptimizerRun RunOptimizer(const DesignProblem& problem, const std::vector<int>& sites,
                          const OptimizerOptions& options, int start_index,
                          const EvaluateFunction& evaluate) {
  return RunOptimizer(problem.Box(sites), sites, options, start_index, evaluate);
}

std::vector<OptimizerRun> RunMultiStart(const DesignProblem& problem,
                                        const std::vector<int>& sites,
                                        const OptimizerOptions& options,
                                        const EvaluateFunction& evaluate) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  const SearchBox box = problem.Box(sites);
  std::vector<OptimizerRun> runs;
  for (int s = 0; s < options.starts; ++s) {
    runs.push_back(RunOptimizer(box, sites, options, s, evaluate));
  }
  return runs;
}

// ---------------------------------------------------------------------------------------------
// Pareto archive.

bool ParetoArchive::Dominates(const Evaluation& a, const Evaluation& b) {
  // Figures as "lower is better".
  const double fa[4] = {a.objective, -a.figures.authority_nm_per_mm, a.figures.peak_force_n,
                        a.figures.gait_deviation_deg};
  const double fb[4] = {b.objective, -b.figures.authority_nm_per_mm, b.figures.peak_force_n,
                        b.figures.gait_deviation_deg};
  bool better = false;
  for (int i = 0; i < 4; ++i) {
    if (fa[i] > fb[i]) return false;
    if (fa[i] < fb[i]) better = true;
  }
  return better;
}

bool ParetoArchive::Insert(long long id, const Evaluation& e) {
  if (!e.feasible || !std::isfinite(e.objective)) return false;
  for (const Entry& x : entries_) {
    if (Dominates(x.evaluation, e)) return false;
    const Evaluation& y = x.evaluation;
    if (y.objective == e.objective &&
        y.figures.authority_nm_per_mm == e.figures.authority_nm_per_mm &&
        y.figures.peak_force_n == e.figures.peak_force_n &&
        y.figures.gait_deviation_deg == e.figures.gait_deviation_deg && x.id <= id) {
      return false;
    }
  }
  std::erase_if(entries_, [&](const Entry& x) { return Dominates(e, x.evaluation); });
  // An equal one with a larger id gives way to this one.
  std::erase_if(entries_, [&](const Entry& x) {
    const Evaluation& y = x.evaluation;
    return y.objective == e.objective &&
           y.figures.authority_nm_per_mm == e.figures.authority_nm_per_mm &&
           y.figures.peak_force_n == e.figures.peak_force_n &&
           y.figures.gait_deviation_deg == e.figures.gait_deviation_deg;
  });
  Entry entry{id, e};
  auto pos = std::lower_bound(entries_.begin(), entries_.end(), entry, [](const Entry& x, const Entry& y) {
    return x.evaluation.objective < y.evaluation.objective ||
           (x.evaluation.objective == y.evaluation.objective && x.id < y.id);
  });
  entries_.insert(pos, std::move(entry));
  return true;
}

}  // namespace primer::design
