#include "study/design_study.h"

#include <cmath>
#include <filesystem>
#include <limits>

#include <map>
#include <set>

#include <yaml-cpp/yaml.h>

#include "common/builtin_files.h"
#include "common/error.h"
#include "common/units.h"
#include "common/yaml_reader.h"
#include "linkage/mechanism_io.h"
#include "plant/plant_io.h"
#include "sensitivity/sensitivity.h"

namespace primer::plant::internal {
// The built-in plant files (plant/plant_io.cc): best_plant.yaml starts from the plant file's
// own text, and a built-in plant has no file on disk.
std::span<const BuiltinFile> BuiltinPlants();
}  // namespace primer::plant::internal

namespace primer::study {

namespace {

// A double as JSON, exactly: finite numbers as numbers (nlohmann writes the shortest text that
// reads back to the same double), the others as "inf", "-inf", "nan".
nlohmann::json Num(double x) {
  if (std::isfinite(x)) return x;
  if (std::isnan(x)) return "nan";
  return x > 0 ? "inf" : "-inf";
}

double ToDouble(const nlohmann::json& j, const std::string& what) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const std::string t = j.get<std::string>();
    if (t == "inf") return std::numeric_limits<double>::infinity();
    if (t == "-inf") return -std::numeric_limits<double>::infinity();
    if (t == "nan") return std::numeric_limits<double>::quiet_NaN();
  }
  PRIMER_THROW(what, ": expected a number, found ", j.dump());
}

double Get(const nlohmann::json& j, const char* key, const std::string& what) {
  PRIMER_THROW_UNLESS(j.is_object() && j.contains(key), what, ": key '", key, "' is missing");
  return ToDouble(j.at(key), what + "." + key);
}

}  // namespace

design::DesignSpace ToDesignSpace(const StudySpec& spec) {
  design::DesignSpace d;
  for (const GeometryVariableSpec& g : spec.design_space.geometry) {
    d.geometry.push_back({g.name, g.lower, g.upper});
  }
  d.candidate_sites = spec.design_space.candidate_sites;
  d.sites_per_wing = spec.design_space.sites_per_wing;
  d.mirrored = spec.design_space.mirrored;
  d.site_half_range_mm = spec.design_space.site_half_range_mm;
  return d;
}

design::DesignOptions ToDesignOptions(const StudySpec& spec) {
  design::DesignOptions o;
  const ScreeningSpec& s = spec.screening;
  o.num_samples = s.num_samples;
  o.stroke_samples = s.stroke_samples;
  o.requirement_nm = spec.requirement.requirement_nm;
  o.roll_rate_to_stop_radps = spec.requirement.roll_rate_to_stop_radps;
  o.max_correction_wingbeats = spec.requirement.max_correction_wingbeats;
  o.peak_sharpness = s.peak_sharpness;
  o.linearity_tolerance = s.linearity_tolerance;
  o.actuator = s.actuator;
  o.min_transmission_deg = s.min_transmission_deg;
  o.lift_tolerance = s.lift_tolerance;
  o.gait_deviation_tolerance_deg = s.gait_deviation_tolerance_deg;
  o.thrust_tolerance = s.thrust_tolerance;
  o.gait_tolerance_deg = s.gait_tolerance_deg;
  o.crank_torque_tolerance = s.crank_torque_tolerance;
  return o;
}

design::OptimizerOptions ToOptimizerOptions(const StudySpec& spec) {
  design::OptimizerOptions o;
  const OptimizerSpec& s = spec.optimizer;
  o.algorithm = design::AlgorithmFromString(s.algorithm);
  o.local_algorithm = design::AlgorithmFromString(s.local_algorithm);
  o.max_evaluations = s.max_evaluations;
  o.starts = s.starts;
  o.seed = spec.seed;
  o.relative_f_tolerance = s.relative_f_tolerance;
  o.relative_x_tolerance = s.relative_x_tolerance;
  o.constraint_tolerance = s.constraint_tolerance;
  o.gradient_step = s.gradient_step;
  o.failure_objective = s.failure_objective;
  o.penalty_weight = s.penalty_weight;
  o.local_max_evaluations = s.local_max_evaluations;
  return o;
}

design::ValidationOptions ToValidationOptions(const StudySpec& spec) {
  design::ValidationOptions o;
  const ValidationSpec& v = spec.validation;
  o.scenarios.clear();
  for (const ScenarioSpec& s : v.scenarios) {
    design::Scenario d;
    d.name = s.name;
    d.stand = design::ScenarioStandFromString(s.stand);
    d.trim = s.trim;
    d.roll_kick_radps = s.roll_kick_radps;
    d.pitch_kick_radps = s.pitch_kick_radps;
    d.yaw_kick_radps = s.yaw_kick_radps;
    d.cycles = s.cycles;
    o.scenarios.push_back(d);
  }
  o.attitude_band_deg = v.attitude_band_deg;
  o.rate_band_radps = v.rate_band_radps;
  o.time_step_s = v.time_step_s;
  o.controller_period_s = v.controller_period_s;
  o.require_attitude_settle = v.require_attitude_settle;
  return o;
}

std::string StatusText(Termination status) {
  return status == Termination::kConverged ? "ok" : std::string(ToString(status));
}

nlohmann::json CandidateToJson(const design::Candidate& c,
                               const std::vector<std::string>& site_names) {
  nlohmann::json geometry = nlohmann::json::array();
  for (double g : c.geometry) geometry.push_back(Num(g));
  return {{"geometry", geometry}, {"sites", c.sites}, {"site_names", site_names}};
}

design::Candidate CandidateFromJson(const nlohmann::json& j) {
  design::Candidate c;
  PRIMER_THROW_UNLESS(j.is_object() && j.contains("geometry") && j.contains("sites"),
                      "record design: 'geometry' and 'sites' are required");
  for (const nlohmann::json& g : j.at("geometry")) c.geometry.push_back(ToDouble(g, "geometry"));
  c.sites = j.at("sites").get<std::vector<int>>();
  return c;
}

nlohmann::json EvaluationToJson(const design::Evaluation& e) {
  nlohmann::json constraints = nlohmann::json::array();
  for (double c : e.constraints) constraints.push_back(Num(c));
  nlohmann::json sites = nlohmann::json::array();
  for (const design::SiteFigures& s : e.sites) {
    sites.push_back({{"name", s.name},
                     {"side", std::string(sensitivity::ToString(s.side))},
                     {"work_j", Num(s.work_j)},
                     {"authority_nm_per_mm", Num(s.authority_nm_per_mm)},
                     {"roll_per_mm", Num(s.roll_per_mm)},
                     {"stroke_needed_mm", Num(s.stroke_needed_mm)},
                     {"stroke_available_mm", Num(s.stroke_available_mm)},
                     {"peak_force_n", Num(s.peak_force_n)},
                     {"linearity", Num(s.linearity)},
                     {"feasible", s.feasible},
                     {"verdict", s.verdict}});
  }
  return {{"objective", Num(e.objective)},
          {"feasible", e.feasible},
          {"constraints", constraints},
          {"figures",
           {{"authority_nm_per_mm", Num(e.figures.authority_nm_per_mm)},
            {"peak_force_n", Num(e.figures.peak_force_n)},
            {"gait_deviation_deg", Num(e.figures.gait_deviation_deg)}}},
          {"sites", sites},
          {"closure_margin", Num(e.closure_margin)},
          {"min_transmission_deg", Num(e.min_transmission_deg)},
          {"lift_n", Num(e.lift_n)},
          {"thrust_n", Num(e.thrust_n)},
          {"shoulder_stroke_deg", Num(e.shoulder_stroke_deg)},
          {"fold_deg", Num(e.fold_deg)},
          {"peak_crank_torque_nm", Num(e.peak_crank_torque_nm)},
          {"requirement_nm", Num(e.requirement_nm)}};
}

EvaluationRecord EvaluationToRecord(const design::Evaluation& e,
                                    const std::vector<std::string>& site_names) {
  EvaluationRecord r;
  r.status = StatusText(e.status);
  r.reason = e.reason;
  r.design = CandidateToJson(e.candidate, site_names);
  r.result = EvaluationToJson(e);
  r.timing = {{"evaluation_s", Num(e.time_s)}};
  return r;
}

design::Evaluation EvaluationFromRecord(const EvaluationRecord& r) {
  const std::string what = "record " + std::to_string(r.task) + "/" + std::to_string(r.index);
  design::Evaluation e;
  e.candidate = CandidateFromJson(r.design);
  e.status = r.status == "ok" ? Termination::kConverged : TerminationFromString(r.status);
  e.reason = r.reason;
  const nlohmann::json& j = r.result;
  e.objective = Get(j, "objective", what);
  e.feasible = j.value("feasible", false);
  for (const nlohmann::json& c : j.at("constraints")) e.constraints.push_back(ToDouble(c, what));
  const nlohmann::json& f = j.at("figures");
  e.figures.authority_nm_per_mm = Get(f, "authority_nm_per_mm", what);
  e.figures.peak_force_n = Get(f, "peak_force_n", what);
  e.figures.gait_deviation_deg = Get(f, "gait_deviation_deg", what);
  for (const nlohmann::json& s : j.at("sites")) {
    design::SiteFigures x;
    x.name = s.at("name").get<std::string>();
    x.side = sensitivity::SideFromString(s.at("side").get<std::string>());
    x.work_j = Get(s, "work_j", what);
    x.authority_nm_per_mm = Get(s, "authority_nm_per_mm", what);
    x.roll_per_mm = Get(s, "roll_per_mm", what);
    x.stroke_needed_mm = Get(s, "stroke_needed_mm", what);
    x.stroke_available_mm = Get(s, "stroke_available_mm", what);
    x.peak_force_n = Get(s, "peak_force_n", what);
    x.linearity = Get(s, "linearity", what);
    x.feasible = s.at("feasible").get<bool>();
    x.verdict = s.at("verdict").get<std::string>();
    e.sites.push_back(x);
  }
  e.closure_margin = Get(j, "closure_margin", what);
  e.min_transmission_deg = Get(j, "min_transmission_deg", what);
  e.lift_n = Get(j, "lift_n", what);
  e.thrust_n = Get(j, "thrust_n", what);
  e.shoulder_stroke_deg = Get(j, "shoulder_stroke_deg", what);
  e.fold_deg = Get(j, "fold_deg", what);
  e.peak_crank_torque_nm = Get(j, "peak_crank_torque_nm", what);
  e.requirement_nm = Get(j, "requirement_nm", what);
  if (r.timing.is_object() && r.timing.contains("evaluation_s")) {
    e.time_s = ToDouble(r.timing.at("evaluation_s"), what);
  }
  return e;
}

nlohmann::json FlightSeriesToJson(const design::FlightSeries& s) {
  auto column = [](const std::vector<double>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (double x : v) a.push_back(Num(x));
    return a;
  };
  auto columns = [&](const std::vector<std::vector<double>>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (const std::vector<double>& c : v) a.push_back(column(c));
    return a;
  };
  return {{"site_names", s.site_names},
          {"time_s", column(s.time_s)},
          {"roll_error_deg", column(s.roll_error_deg)},
          {"pitch_error_deg", column(s.pitch_error_deg)},
          {"yaw_error_deg", column(s.yaw_error_deg)},
          {"roll_rate_radps", column(s.roll_rate_radps)},
          {"left_length_m", columns(s.left_length_m)},
          {"right_length_m", columns(s.right_length_m)}};
}

design::FlightSeries FlightSeriesFromJson(const nlohmann::json& j, const std::string& what) {
  PRIMER_THROW_UNLESS(j.is_object(), what, ": a flight series must be a JSON object");
  auto need = [&](const char* key) -> const nlohmann::json& {
    PRIMER_THROW_UNLESS(j.contains(key) && j.at(key).is_array(), what, ": key '", key,
                        "' is missing or not an array");
    return j.at(key);
  };
  auto column = [&](const nlohmann::json& a, const std::string& key) {
    std::vector<double> v;
    PRIMER_THROW_UNLESS(a.is_array(), what, ": '", key, "' is not an array");
    for (const nlohmann::json& x : a) v.push_back(ToDouble(x, what + ": '" + key + "'"));
    return v;
  };
  design::FlightSeries s;
  for (const nlohmann::json& n : need("site_names")) {
    PRIMER_THROW_UNLESS(n.is_string(), what, ": 'site_names' holds a non-string");
    s.site_names.push_back(n.get<std::string>());
  }
  s.time_s = column(need("time_s"), "time_s");
  s.roll_error_deg = column(need("roll_error_deg"), "roll_error_deg");
  s.pitch_error_deg = column(need("pitch_error_deg"), "pitch_error_deg");
  s.yaw_error_deg = column(need("yaw_error_deg"), "yaw_error_deg");
  s.roll_rate_radps = column(need("roll_rate_radps"), "roll_rate_radps");
  for (const char* key : {"left_length_m", "right_length_m"}) {
    std::vector<std::vector<double>>& out =
        std::string(key) == "left_length_m" ? s.left_length_m : s.right_length_m;
    for (const nlohmann::json& c : need(key)) out.push_back(column(c, key));
    PRIMER_THROW_UNLESS(out.size() == s.site_names.size(), what, ": '", key, "' has ",
                        out.size(), " columns for ", s.site_names.size(), " sites");
  }
  const std::size_t n = s.time_s.size();
  auto same = [&](const std::vector<double>& v, const std::string& key) {
    PRIMER_THROW_UNLESS(v.size() == n, what, ": '", key, "' has ", v.size(),
                        " samples, 'time_s' has ", n);
  };
  same(s.roll_error_deg, "roll_error_deg");
  same(s.pitch_error_deg, "pitch_error_deg");
  same(s.yaw_error_deg, "yaw_error_deg");
  same(s.roll_rate_radps, "roll_rate_radps");
  for (const auto& c : s.left_length_m) same(c, "left_length_m");
  for (const auto& c : s.right_length_m) same(c, "right_length_m");
  return s;
}

nlohmann::json ValidationToJson(const design::ValidationResult& v) {
  nlohmann::json scenarios = nlohmann::json::array();
  for (const design::ScenarioResult& s : v.scenarios) {
    scenarios.push_back({{"name", s.name},
                         {"status", StatusText(s.status)},
                         {"reason", s.reason},
                         {"duration_s", Num(s.duration_s)},
                         {"roll_rate_settle_cycles", Num(s.roll_rate_settle_cycles)},
                         {"attitude_settle_cycles", Num(s.attitude_settle_cycles)},
                         {"peak_attitude_error_deg", Num(s.peak_attitude_error_deg)},
                         {"primer_work_j", Num(s.primer_work_j)},
                         {"peak_primer_force_n", Num(s.peak_primer_force_n)},
                         {"controller_calls", s.controller_calls},
                         {"solver_failures", s.solver_failures},
                         {"tumbled", s.tumbled},
                         {"trim_orbit_residual", Num(s.trim_orbit_residual)}});
    if (!s.series.empty()) scenarios.back()["series"] = FlightSeriesToJson(s.series);
  }
  return {{"passed", v.IsUsable()},
          {"controller", v.controller},
          {"scenarios", scenarios},
          {"worst_attitude_settle_cycles", Num(v.worst_attitude_settle_cycles)},
          {"worst_peak_attitude_error_deg", Num(v.worst_peak_attitude_error_deg)},
          {"total_primer_work_j", Num(v.total_primer_work_j)},
          {"peak_primer_force_n", Num(v.peak_primer_force_n)}};
}

namespace {

// Wall-clock figures of a validation: recorded, but not what makes two runs equal.
nlohmann::json ValidationTiming(const design::ValidationResult& v) {
  nlohmann::json scenarios = nlohmann::json::array();
  for (const design::ScenarioResult& s : v.scenarios) {
    scenarios.push_back({{"name", s.name},
                         {"solve_time_p50_s", Num(s.solve_time_p50_s)},
                         {"solve_time_p90_s", Num(s.solve_time_p90_s)},
                         {"solve_time_p99_s", Num(s.solve_time_p99_s)},
                         {"solve_time_max_s", Num(s.solve_time_max_s)},
                         {"wall_time_s", Num(s.wall_time_s)}});
  }
  return {{"wall_time_s", Num(v.wall_time_s)}, {"scenarios", scenarios}};
}

EvaluationRecord ValidationRecord(const design::ValidationResult& v) {
  EvaluationRecord r;
  r.status = StatusText(v.status);
  r.reason = v.reason;
  r.result = ValidationToJson(v);
  r.timing = ValidationTiming(v);
  return r;
}

}  // namespace

nlohmann::json OptimizerRunToJson(const design::OptimizerRun& run) {
  nlohmann::json history = nlohmann::json::array();
  for (double h : run.history) history.push_back(Num(h));
  return {{"start_index", run.start_index},
          {"sites", run.sites},
          {"termination", std::string(ToString(run.termination))},
          {"backend_status", run.backend_status},
          {"message", run.message},
          {"evaluations", run.evaluations},
          {"best_index", run.best_index},
          {"history", history},
          {"history_feasible", run.history_feasible}};
}

DesignStudy::DesignStudy(const StudyFile& study) : study_(study) {
  const StudySpec& spec = study_.spec;
  std::string why;
  PRIMER_THROW_UNLESS(spec.IsValid(&why), study_.file, ": ", why);
  plant_ = plant::LoadPlant(study_.plant_path);
  if (!study_.mechanism_path.empty()) {
    plant_.mechanism = linkage::LoadMechanism(study_.mechanism_path);
    // The plant's primer sites (the paper's) only where the new mechanism has them with a
    // range; the design space names its own candidate sites.
    std::vector<std::string> kept;
    for (const std::string& name : plant_.primer_sites) {
      const int i = plant_.mechanism.ParameterIndex(name);
      if (i >= 0 && plant_.mechanism.parameters[i].has_primer()) kept.push_back(name);
    }
    plant_.primer_sites = kept;
  }
  const design::DesignOptions options = ToDesignOptions(spec);
  try {
    problem_ = std::make_unique<design::DesignProblem>(plant_, ToDesignSpace(spec), options);
  } catch (const Error& e) {
    PRIMER_THROW(study_.file, ": field 'design_space': ", e.what());
  }
  optimizer_ = ToOptimizerOptions(spec);
  PRIMER_THROW_UNLESS(optimizer_.IsValid(&why), study_.file, ": field 'optimizer': ", why);
  validation_ = ToValidationOptions(spec);
  PRIMER_THROW_UNLESS(validation_.IsValid(&why), study_.file, ": field 'validation': ", why);
  design::PdFactoryOptions pd;
  pd.gain_factor = spec.validation.pd_gain_factor;
  pd.kd_m_per_radps2 = spec.validation.pd_kd_m_per_radps2;
  pd.roll_angle_gain_per_s = spec.validation.pd_roll_angle_gain_per_s;
  factory_ = spec.validation.controller == "mpc" ? design::MakeMpcFactory(spec.validation.mpc)
                                                : design::MakePdFactory(pd);
  choices_ = problem_->SiteChoices();
  runs_.assign(choices_.size() * static_cast<std::size_t>(spec.optimizer.starts), nullptr);
  if (!plant_.primer_sites.empty()) {
    design::DesignSpace paper;
    paper.candidate_sites = plant_.primer_sites;
    paper.sites_per_wing = static_cast<int>(plant_.primer_sites.size());
    paper.mirrored = true;
    reference_ = std::make_unique<design::DesignProblem>(plant_, paper, options);
  }
}

std::vector<StudyTask> DesignStudy::Tasks() const {
  std::vector<StudyTask> tasks;
  for (std::size_t c = 0; c < choices_.size(); ++c) {
    for (int s = 0; s < study_.spec.optimizer.starts; ++s) {
      StudyTask t;
      t.id = static_cast<int>(tasks.size());
      t.seed = static_cast<std::uint64_t>(study_.spec.seed);
      t.description = {{"choice", c},
                       {"start", s},
                       {"sites", choices_[c]},
                       {"site_names", problem_->SiteNames(choices_[c])}};
      tasks.push_back(t);
    }
  }
  return tasks;
}

TaskFunction DesignStudy::MakeTaskFunction() {
  return [this](const StudyTask& task, TaskContext* context) {
    const std::vector<int>& sites = choices_.at(task.description["choice"].get<std::size_t>());
    const std::vector<std::string> names = problem_->SiteNames(sites);
    const int start = task.description["start"].get<int>();
    const design::OptimizerRun run = design::RunOptimizer(
        *problem_, sites, optimizer_, start,
        [&](const design::Candidate& candidate, int index) {
          const EvaluationRecord record = context->Evaluate(index, [&] {
            return EvaluationToRecord(problem_->Evaluate(candidate), names);
          });
          design::Evaluation e = EvaluationFromRecord(record);
          // A served record must be the candidate the optimizer asks for now; if not, the
          // store was written by another build or study and cannot be resumed faithfully.
          PRIMER_THROW_UNLESS(e.candidate.geometry == candidate.geometry &&
                                  e.candidate.sites == candidate.sites,
                              "results store: task ", task.id, " evaluation ", index,
                              " was recorded for another candidate; the store does not belong "
                              "to this study and build (start it afresh in a new directory)");
          return e;
        });
    std::lock_guard<std::mutex> lock(mutex_);
    runs_.at(task.id) = OptimizerRunToJson(run);
  };
}

ValidationFunction DesignStudy::MakeValidationFunction() const {
  return [this](const EvaluationRecord& finalist) {
    const design::Candidate candidate = CandidateFromJson(finalist.design);
    return ValidationRecord(
        design::ValidateDesign(*problem_, candidate, validation_, factory_));
  };
}

std::vector<EvaluationRecord> DesignStudy::RunReference(StudyRunner* runner) const {
  std::vector<EvaluationRecord> records;
  if (!reference_) return records;
  design::Candidate paper;
  for (int i = 0; i < static_cast<int>(plant_.primer_sites.size()); ++i) paper.sites.push_back(i);
  const std::uint64_t seed = static_cast<std::uint64_t>(study_.spec.seed);
  records.push_back(runner->Extra(RecordKind::kReference, 0, 0, seed, [&] {
    return EvaluationToRecord(reference_->Evaluate(paper), plant_.primer_sites);
  }));
  if (study_.spec.compare_with_paper && !study_.spec.validation.scenarios.empty()) {
    records.push_back(runner->Extra(RecordKind::kReference, 0, 1, seed, [&] {
      EvaluationRecord r =
          ValidationRecord(design::ValidateDesign(*reference_, paper, validation_, factory_));
      r.design = CandidateToJson(paper, plant_.primer_sites);
      return r;
    }));
  }
  return records;
}

std::vector<nlohmann::json> DesignStudy::TaskRuns() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return runs_;
}

namespace {

std::string PlantText(const std::string& plant_path) {
  if (const BuiltinFile* b = FindBuiltin(plant::internal::BuiltinPlants(), plant_path)) {
    return b->text;
  }
  return ReadTextFile(plant_path, "plant file");
}

// The text of a built-in mechanism `name`, or "" if it is not one.
std::string_view BuiltinMechanism(const std::string& name) {
  for (const std::string& b : linkage::BuiltinMechanismNames()) {
    if (b == name) return linkage::BuiltinMechanismText(name);
  }
  return {};
}

std::string Emit(const YAML::Node& node, const std::string& header) {
  YAML::Emitter emitter;
  emitter.SetIndent(2);
  emitter.SetDoublePrecision(12);  // file units (mm, deg): far below any tolerance
  emitter << node;
  return header + emitter.c_str() + "\n";
}

}  // namespace

std::string DesignStudy::MechanismFileText(const design::Candidate& candidate) const {
  const design::BuiltMechanism built = problem_->BuildMechanism(candidate);
  PRIMER_THROW_UNLESS(built.status == Termination::kConverged,
                      "best design: the mechanism cannot be built: ", built.reason);
  // The mechanism file's own text: the study's `mechanism`, or the plant file's.
  std::string text;
  if (!study_.mechanism_path.empty()) {
    const std::string_view builtin = BuiltinMechanism(study_.mechanism_path);
    text = builtin.empty() ? ReadTextFile(study_.mechanism_path, "mechanism file")
                           : std::string(builtin);
  } else {
    const YAML::Node plant = YAML::Load(PlantText(study_.plant_path));
    const std::string name = plant["mechanism"].as<std::string>();
    const std::string_view builtin = BuiltinMechanism(name);
    if (!builtin.empty()) {
      text = std::string(builtin);
    } else {
      std::filesystem::path path(name);
      if (path.is_relative()) {
        path = std::filesystem::path(study_.plant_path).parent_path() / path;
      }
      text = ReadTextFile(path.string(), "mechanism file");
    }
  }
  YAML::Node root = YAML::Load(text);
  const std::vector<std::string> chosen = problem_->SiteNames(candidate.sites);
  const std::set<std::string> sites(chosen.begin(), chosen.end());
  YAML::Node parameters = root["parameters"];
  for (const linkage::Parameter& p : built.mechanism.parameters) {
    if (!parameters[p.name]) continue;
    YAML::Node node = parameters[p.name];
    node["value"] = p.ToFileUnit(p.value);
    if (sites.count(p.name) != 0 && p.has_primer()) {
      YAML::Node range(YAML::NodeType::Sequence);
      range.push_back(p.ToFileUnit(*p.primer_min));
      range.push_back(p.ToFileUnit(*p.primer_max));
      range.SetStyle(YAML::EmitterStyle::Flow);
      node["primer"] = range;
    } else if (node["primer"]) {
      node.remove("primer");
    }
  }
  std::string header = "# The best design of study '" + study_.spec.name +
                       "' (primer study): the baseline mechanism with the optimized geometry "
                       "and primer ranges on its chosen sites only (";
  for (std::size_t i = 0; i < chosen.size(); ++i) header += (i ? ", " : "") + chosen[i];
  header += ").\n";
  return Emit(root, header);
}

std::string DesignStudy::PlantFileText(const design::Candidate& candidate,
                                       const std::string& mechanism_file) const {
  YAML::Node root = YAML::Load(PlantText(study_.plant_path));
  root["mechanism"] = mechanism_file;
  YAML::Node sites(YAML::NodeType::Sequence);
  std::vector<std::string> names = problem_->SiteNames(candidate.sites);
  std::set<std::string> unique;
  for (const std::string& n : names) {
    if (unique.insert(n).second) sites.push_back(n);
  }
  sites.SetStyle(YAML::EmitterStyle::Flow);
  root["primer_sites"] = sites;
  // The screened actuator class's speed limit, as the validation flew it
  // (DesignProblem::BuildPlantParameters).
  const sensitivity::ActuatorClass& actuator = problem_->screening_options().actuator;
  root["primer_actuator"]["rate_limit_mmps"] = MetresToMillimetres(actuator.max_speed_mps);
  return Emit(root, "# The plant of study '" + study_.spec.name +
                        "' with its best design (primer study): the study's plant file with "
                        "mechanism " + mechanism_file + ", its primer sites and the " +
                        actuator.name + " actuator's speed limit.\n");
}

namespace {

nlohmann::json Point(const Vector2d& p) { return {Num(p.x()), Num(p.y())}; }

// The record's objective, or +inf.
double ObjectiveOf(const EvaluationRecord& r) {
  const auto it = r.result.find("objective");
  if (it == r.result.end()) return std::numeric_limits<double>::infinity();
  return ToDouble(*it, "objective");
}

// A record for summary.json: the flights' series stay in evaluations.jsonl only.
nlohmann::json Brief(const EvaluationRecord& r) {
  nlohmann::json result = r.result;
  if (result.is_object() && result.contains("scenarios") && result["scenarios"].is_array()) {
    for (nlohmann::json& s : result["scenarios"]) {
      if (s.is_object()) s.erase("series");
    }
  }
  return {{"kind", ToString(r.kind)}, {"task", r.task},     {"index", r.index},
          {"status", r.status},       {"reason", r.reason}, {"design", r.design},
          {"result", result}};
}

}  // namespace

nlohmann::json DesignStudy::Picture(const design::Candidate* candidate,
                                    const std::vector<std::string>& site_names) const {
  nlohmann::json out;
  try {
    plant::PlantParameters plant = candidate != nullptr
                                       ? problem_->BuildPlantParameters(*candidate)
                                       : plant_;
    const plant::PlantModel plant_model(plant);
    const sensitivity::SensitivityModel model(plant_model);
    std::string list;
    for (const std::string& n : site_names) {
      if (list.find(n) == std::string::npos) list += (list.empty() ? "" : ",") + n;
    }
    sensitivity::SensitivityOptions options = problem_->screening_options();
    options.keep_series = true;
    sensitivity::SensitivityResult result;
    const sensitivity::SensitivitySummary summary = sensitivity::ScreenSites(
        model, sensitivity::ParseSites(model.linkage(), list, {sensitivity::Side::kLeft}),
        options, &result);
    out["status"] = StatusText(summary.termination);
    const sensitivity::LinkageDrawing& d = result.drawing;
    nlohmann::json links = nlohmann::json::array();
    for (const auto& link : d.links) {
      nlohmann::json poly = nlohmann::json::array();
      for (const Vector2d& p : link) poly.push_back(Point(p));
      links.push_back(poly);
    }
    nlohmann::json ground = nlohmann::json::array();
    for (const Vector2d& p : d.ground) ground.push_back(Point(p));
    nlohmann::json arrows = nlohmann::json::array();
    for (const auto& a : d.arrows) {
      const sensitivity::SiteSensitivity& site = result.sites.at(a.site);
      arrows.push_back({{"site", site.name},
                        {"work_j", Num(site.work_j)},
                        {"base", Point(a.base)},
                        {"direction", Point(a.direction)}});
    }
    out["drawing"] = {{"crank_rad", Num(d.crank_rad)}, {"links", links},
                      {"link_names", d.link_names},    {"ground", ground},
                      {"arrows", arrows}};
    nlohmann::json crank = nlohmann::json::array(), shoulder = nlohmann::json::array(),
                   distal = nlohmann::json::array();
    for (Eigen::Index i = 0; i < result.crank_angle.size(); ++i) {
      crank.push_back(Num(result.crank_angle[i] * 180.0 / 3.14159265358979323846));
      if (i < result.shoulder.size()) {
        shoulder.push_back(Num(result.shoulder[i] * 180.0 / 3.14159265358979323846));
      }
      if (i < result.distal.size()) {
        distal.push_back(Num(result.distal[i] * 180.0 / 3.14159265358979323846));
      }
    }
    out["gait"] = {{"crank_deg", crank}, {"shoulder_deg", shoulder}, {"distal_deg", distal}};
    out["requirement"] = result.requirement.formula;
  } catch (const Error& e) {
    out["status"] = "failed";
    out["reason"] = e.what();
  }
  return out;
}

nlohmann::json DesignStudy::Summary(const RunnerSummary& run,
                                    const std::vector<EvaluationRecord>& reference) const {
  nlohmann::json j;
  j["study_file"] = study_.file;
  j["study"] = StudyToJson(study_.spec);
  j["constraint_names"] = design::ConstraintNames();
  nlohmann::json geometry_names = nlohmann::json::array();
  for (const GeometryVariableSpec& g : study_.spec.design_space.geometry) {
    geometry_names.push_back(g.name);
  }
  j["geometry_names"] = geometry_names;
  j["baseline_geometry"] = problem_->BaselineGeometry();
  j["requirement_nm"] = Num(problem_->screening_options().requirement_nm);
  int failed = 0, feasible = 0;
  for (const EvaluationRecord& r : run.screening) {
    failed += r.status != "ok";
    feasible += r.status == "ok" && r.result.value("feasible", false);
  }
  j["counts"] = {{"tasks", Tasks().size()},
                 {"evaluations", run.screening.size()},
                 {"failed", failed},
                 {"feasible", feasible},
                 {"finalists", run.validations.size()},
                 {"served_from_store", run.num_served},
                 {"computed", run.num_computed}};
  j["jobs"] = run.jobs_used;
  j["ranks"] = run.ranks_used;
  j["wall_time_s"] = Num(run.wall_time_s);

  // Tasks and their convergence (the optimizer runs of this process; on MPI rank 0 the other
  // ranks' runs are rebuilt from the records: history = objectives in index order).
  const std::vector<StudyTask> tasks = Tasks();
  const std::vector<nlohmann::json> runs = TaskRuns();
  nlohmann::json task_list = nlohmann::json::array();
  for (const StudyTask& t : tasks) {
    nlohmann::json entry = {{"id", t.id}, {"description", t.description}};
    if (!runs[t.id].is_null()) entry["run"] = runs[t.id];
    nlohmann::json history = nlohmann::json::array();
    for (const EvaluationRecord& r : run.screening) {
      if (r.task == t.id) history.push_back(Num(ObjectiveOf(r)));
    }
    entry["history"] = history;
    task_list.push_back(entry);
  }
  j["tasks"] = task_list;

  // Finalists, validations, best.
  nlohmann::json finalists = nlohmann::json::array();
  for (std::size_t k = 0; k < run.validations.size(); ++k) {
    const EvaluationRecord& v = run.validations[k];
    nlohmann::json f = {{"rank", k}, {"validation", Brief(v)}};
    for (const EvaluationRecord& r : run.screening) {
      if (r.design == v.design && r.status == "ok") {
        f["screening"] = Brief(r);
        break;
      }
    }
    finalists.push_back(f);
  }
  j["finalists"] = finalists;
  j["best_finalist"] = run.best;

  // Rejections: why evaluations failed or were infeasible, counted by reason.
  std::map<std::string, int> reasons;
  const std::vector<std::string>& names = design::ConstraintNames();
  for (const EvaluationRecord& r : run.screening) {
    if (r.status != "ok") {
      reasons[r.status + ": " + r.reason.substr(0, 120)]++;
    } else if (!r.result.value("feasible", false)) {
      const nlohmann::json& c = r.result.at("constraints");
      std::string violated;
      for (std::size_t i = 0; i < c.size() && i < names.size(); ++i) {
        if (ToDouble(c[i], "constraint") > study_.spec.optimizer.constraint_tolerance) {
          violated += (violated.empty() ? "" : ", ") + names[i];
        }
      }
      if (violated.empty()) {
        // Every constraint within the optimizer's tolerance, but above 0 (design's verdict).
        for (std::size_t i = 0; i < c.size() && i < names.size(); ++i) {
          if (ToDouble(c[i], "constraint") > 0) violated += (violated.empty() ? "" : ", ") + names[i];
        }
        violated += " (within the optimizer's constraint tolerance)";
      }
      reasons["infeasible: " + violated]++;
    }
  }
  nlohmann::json rejections = nlohmann::json::array();
  for (const auto& [reason, count] : reasons) rejections.push_back({{"reason", reason}, {"count", count}});
  j["rejections"] = rejections;

  // Pareto front over the feasible screening records.
  design::ParetoArchive archive;
  for (std::size_t i = 0; i < run.screening.size(); ++i) {
    const EvaluationRecord& r = run.screening[i];
    if (r.status == "ok" && r.result.value("feasible", false)) {
      archive.Insert(static_cast<long long>(i), EvaluationFromRecord(r));
    }
  }
  nlohmann::json pareto = nlohmann::json::array();
  for (const auto& e : archive.entries()) {
    const EvaluationRecord& r = run.screening[e.id];
    pareto.push_back({{"task", r.task},
                      {"index", r.index},
                      {"objective", Num(e.evaluation.objective)},
                      {"authority_nm_per_mm", Num(e.evaluation.figures.authority_nm_per_mm)},
                      {"peak_force_n", Num(e.evaluation.figures.peak_force_n)},
                      {"gait_deviation_deg", Num(e.evaluation.figures.gait_deviation_deg)},
                      {"site_names", r.design.value("site_names", nlohmann::json::array())}});
  }
  j["pareto"] = pareto;

  // The paper's sites at the baseline geometry.
  nlohmann::json paper = nlohmann::json::object();
  for (const EvaluationRecord& r : reference) {
    paper[r.index == 0 ? "screening" : "validation"] = Brief(r);
  }
  j["paper"] = paper;
  const double paper_w =
      paper.contains("screening") && reference[0].status == "ok" ? ObjectiveOf(reference[0])
                                                                 : -1.0;

  // The best design: against the nominal geometry at the same sites (task start 0, index 0
  // begins at the baseline geometry) and the paper's sites.
  if (run.best >= 0) {
    const EvaluationRecord& v = run.validations[run.best];
    const design::Candidate best = CandidateFromJson(v.design);
    const std::vector<std::string> site_names = problem_->SiteNames(best.sites);
    nlohmann::json b = {{"design", v.design}, {"validation", Brief(v)}};
    double best_w = -1;
    for (const EvaluationRecord& r : run.screening) {
      if (r.design == v.design && r.status == "ok") {
        b["screening"] = Brief(r);
        best_w = ObjectiveOf(r);
        break;
      }
    }
    b["objective_j"] = Num(best_w);
    const design::Evaluation nominal =
        problem_->Evaluate(design::Candidate{problem_->BaselineGeometry(), best.sites});
    b["nominal_at_same_sites"] = EvaluationToJson(nominal);
    b["nominal_objective_j"] = Num(nominal.objective);
    if (paper_w > 0 && best_w > 0) b["paper_over_best"] = Num(paper_w / best_w);
    b["paper_objective_j"] = Num(paper_w);
    j["best"] = b;
    j["pictures"] = {{"best", Picture(&best, site_names)},
                     {"nominal", Picture(nullptr, site_names)},
                     {"paper", Picture(nullptr, plant_.primer_sites)}};
  } else {
    j["best"] = nullptr;
    j["pictures"] = {{"paper", Picture(nullptr, plant_.primer_sites)}};
  }
  return j;
}

std::vector<std::string> DesignStudy::InputFiles() const {
  std::vector<std::string> files = {study_.file, study_.plant_path};
  if (!plant_.file.empty()) files.push_back(plant_.file);
  if (!plant_.mechanism.file.empty()) files.push_back(plant_.mechanism.file);
  if (!study_.mechanism_path.empty()) files.push_back(study_.mechanism_path);
  return files;
}

}  // namespace primer::study
