#pragma once

/// @file
/// The report of a design study (`primer study`, `primer report DIR`): built from the files
/// of the study directory alone — summary.json and evaluations.jsonl — with no computation of
/// the design layer (the study writes what the report draws: pictures, histories, figures).
///
/// Contents: the best design against the nominal Aerobat at the same sites and the paper's
/// sites (work per correction and the ratio), the linkage drawings side by side (nominal with
/// the paper's sites, best with its sites) and the gait overlay, figures of merit, the
/// closed-loop validation metrics of the finalists and of the paper's sites, the Pareto front,
/// the convergence history of the tasks that reached a feasible design, the finalists and the
/// reasons the other evaluations were rejected, and the study in effect.

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "report/html_report.h"
#include "report/plot.h"
#include "study/results_store.h"

namespace primer::report {

/// One row of the report's Pareto table: an entry of summary.json's "pareto" list and the later
/// entries that repeat it (FoldParetoRepeats).
struct ParetoRow {
  nlohmann::json entry;
  std::vector<nlohmann::json> repeats;
};

/// Relative agreement (in each of W, authority, peak force and gait deviation) under which two
/// Pareto entries at the same sites are one design point reached twice.
inline constexpr double kParetoRepeatTolerance = 1e-3;

/// The Pareto list (sorted by W, then evaluation) with each entry that agrees with an earlier
/// row's entry — the same site names and every figure within kParetoRepeatTolerance relative (a
/// floor of 1e-12 in the figure's units, for zeros) — folded into that row: different
/// optimizer starts that converged to one optimum are not distinct trade-offs. Order-preserving
/// and deterministic for a given list. The archive itself keeps them (design/design.h: only
/// exact repeats are dropped there, so that its content does not depend on the order in which
/// parallel evaluations arrive).
std::vector<ParetoRow> FoldParetoRepeats(const nlohmann::json& pareto);

/// The convergence history's lines: per optimizer task that reached a feasible design, the
/// best feasible W so far against the evaluation index (NaN before its first feasible one),
/// taken in index order whatever order the records arrived in (a resume interleaves them).
struct ConvergenceLines {
  std::vector<Series> lines;  ///< the tasks with the lowest best W first, at most max_lines
  int tasks = 0;              ///< tasks with at least one screening record
  int tasks_feasible = 0;     ///< ... of which reached a feasible design (may exceed lines)
};
/// `labels`: the legend text per task id (a task without one is "task <id>").
ConvergenceLines BestSoFarByTask(const std::vector<study::EvaluationRecord>& records,
                                 const std::map<int, std::string>& labels,
                                 std::size_t max_lines);

/// The `primer simulate` command that flies one validation scenario of the study again on a
/// plant file (best_plant.yaml for the best design), with every controller setting the
/// validation used spelled out (none left to simulate's own defaults, whose lead margin is
/// 0.1, not the studies' usual 0.9). `caveats` lists what the command cannot reproduce (an MPC
/// option simulate has no flag for that differs from its default, a PD validation's gains);
/// empty when the flight is the validation's own.
struct ValidationCommand {
  std::string scenario;
  std::string command;
  std::vector<std::string> caveats;
};
/// `validation`: summary.json's study.validation; `duration_s` per scenario name, from the
/// validation records (cycles / flapping frequency). @throws primer::Error naming a missing key.
std::vector<ValidationCommand> ValidationCommands(const nlohmann::json& validation,
                                                  const std::map<std::string, double>& duration_s,
                                                  const std::string& plant_file);

/// The report page. `summary` is summary.json, `records` the log.
/// @throws primer::Error naming the key for a summary that lacks what the report needs.
HtmlReport StudyHtmlReport(const nlohmann::json& summary,
                           const std::vector<study::EvaluationRecord>& records);

/// Renders StudyHtmlReport with gnuplot's working directories inside `directory` (so that a
/// kill while plotting leaves nothing in /tmp; the results store removes them).
std::string RenderStudyReport(const nlohmann::json& summary,
                              const std::vector<study::EvaluationRecord>& records,
                              const std::string& directory);

/// A few lines for the terminal: the best design, its work per correction against the
/// paper's sites, and its validation.
std::string StudyBriefReport(const nlohmann::json& summary);

}  // namespace primer::report
