#pragma once

/// @file
/// A study file turned into work for the runner (study/runner.h) on the design layer
/// (design/design.h, design/validation.h):
/// - tasks: every site choice of the design space (DesignProblem::SiteChoices, in its order)
///   times every start 0..optimizer.starts-1; task id = choice · starts + start; each task is
///   one deterministic RunOptimizer whose evaluations go through the runner (served from the
///   store on --resume);
/// - validation: ValidateDesign of a finalist with the study's scenarios and controller;
/// - reference: the paper's primer sites (the plant file's primer_sites, all of them sharing
///   the correction) at the baseline geometry, screened (record "reference" 0) and, if
///   compare_with_paper, validated (record "reference" 1).
/// Records hold the design layer's results as JSON (EvaluationToJson and friends): numbers
/// round-trip exactly, ±infinity and NaN as the strings "inf", "-inf", "nan".

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "design/design.h"
#include "design/validation.h"
#include "study/runner.h"
#include "study/study_file.h"

namespace primer::study {

/// The design layer's option structs from a study spec.
design::DesignSpace ToDesignSpace(const StudySpec& spec);
design::DesignOptions ToDesignOptions(const StudySpec& spec);
design::OptimizerOptions ToOptimizerOptions(const StudySpec& spec);
design::ValidationOptions ToValidationOptions(const StudySpec& spec);

/// A screening evaluation as a record's (design, result) and back, exactly.
nlohmann::json CandidateToJson(const design::Candidate& candidate,
                               const std::vector<std::string>& site_names);
design::Candidate CandidateFromJson(const nlohmann::json& json);
nlohmann::json EvaluationToJson(const design::Evaluation& evaluation);
/// A screening record of an evaluation (status, reason, design, result; timing: its wall time).
EvaluationRecord EvaluationToRecord(const design::Evaluation& evaluation,
                                    const std::vector<std::string>& site_names);
/// The evaluation a screening record holds (the inverse of EvaluationToRecord but the time).
/// @throws primer::Error for a malformed record.
design::Evaluation EvaluationFromRecord(const EvaluationRecord& record);
/// A validation's record result; each flown scenario's entry holds its FlightSeries under
/// "series" (FlightSeriesToJson), so a record carries its own flights and a resumed study
/// has exactly the data of an uninterrupted one (one line, one write).
nlohmann::json ValidationToJson(const design::ValidationResult& validation);

/// A flight series as columns: {"site_names": [..], "time_s": [..], "roll_error_deg": [..],
/// "pitch_error_deg": [..], "yaw_error_deg": [..], "roll_rate_radps": [..], "left_length_m":
/// [[..] per site], "right_length_m": [[..] per site]}; non-finite values as "nan"/"inf"/"-inf".
/// Full double precision: FlightSeriesFromJson(FlightSeriesToJson(s)) == s for finite s.
nlohmann::json FlightSeriesToJson(const design::FlightSeries& series);
/// @throws primer::Error naming `what` and the missing or malformed key, or columns of
///   different lengths.
design::FlightSeries FlightSeriesFromJson(const nlohmann::json& json, const std::string& what);

/// The status text of a record for a Termination: "ok" for kConverged, else its name.
std::string StatusText(Termination status);

/// What one task's optimizer run did (for the report's convergence history), as JSON.
nlohmann::json OptimizerRunToJson(const design::OptimizerRun& run);

/// The study's problem, tasks and the functions the runner calls.
class DesignStudy {
 public:
  /// Loads the plant (and mechanism), builds the problem and checks everything the design
  /// layer checks (site and variable names, ...).
  /// @throws primer::Error (exit 2) for anything wrong in the study, naming the field.
  explicit DesignStudy(const StudyFile& study);

  const StudyFile& study() const { return study_; }
  const design::DesignProblem& problem() const { return *problem_; }
  /// The reference problem (the paper's sites), or null if the plant has no primer sites.
  const design::DesignProblem* reference_problem() const { return reference_.get(); }

  /// Tasks (file comment).
  std::vector<StudyTask> Tasks() const;
  /// Runs a task; keeps its OptimizerRun for TaskRuns().
  TaskFunction MakeTaskFunction();
  /// Validates a finalist.
  ValidationFunction MakeValidationFunction() const;
  /// The reference's screening (index 0) and validation (index 1) through the runner.
  std::vector<EvaluationRecord> RunReference(StudyRunner* runner) const;

  /// Per task id: its optimizer run as JSON (null for tasks this process did not run).
  std::vector<nlohmann::json> TaskRuns() const;

  /// best.yaml: the baseline mechanism file with the candidate's geometry values and primer
  /// ranges on its chosen sites only (file units), for `primer gait --mechanism` and
  /// `primer sensitivity --mechanism`. @throws primer::Error if it cannot be built.
  std::string MechanismFileText(const design::Candidate& candidate) const;
  /// best_plant.yaml: the study's plant file with `mechanism: <mechanism_file>` and the chosen
  /// sites as primer_sites, for `primer simulate --plant` and `primer sensitivity --plant`.
  std::string PlantFileText(const design::Candidate& candidate,
                            const std::string& mechanism_file) const;

  /// The linkage drawing (at the reference crank angle, every chosen site as an arrow) and the
  /// gait (θ5, θ6 over the cycle) of a design, computed here so that the report only draws:
  /// {"drawing": {...}, "gait": {...}, "status": ...}. `candidate` null: the baseline plant
  /// with the sites `site_names`. Never throws for a design that cannot be screened
  /// (status and reason instead).
  nlohmann::json Picture(const design::Candidate* candidate,
                         const std::vector<std::string>& site_names) const;

  /// summary.json (see the README "Study outputs"): the study in effect, counts, the tasks'
  /// convergence histories, finalists and their validations, the best design against the
  /// nominal geometry and the paper's sites, the Pareto front, and the pictures.
  nlohmann::json Summary(const RunnerSummary& run,
                         const std::vector<EvaluationRecord>& reference) const;

  /// Inputs of the run (for the output plan): the study file, plant and mechanism files.
  std::vector<std::string> InputFiles() const;

 private:
  StudyFile study_;
  plant::PlantParameters plant_;
  std::unique_ptr<design::DesignProblem> problem_;
  std::unique_ptr<design::DesignProblem> reference_;
  design::OptimizerOptions optimizer_;
  design::ValidationOptions validation_;
  design::ControllerFactory factory_;
  std::vector<std::vector<int>> choices_;
  mutable std::mutex mutex_;
  std::vector<nlohmann::json> runs_;
};

}  // namespace primer::study
