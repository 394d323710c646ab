#pragma once

/// @file
/// The study runner: schedules a study's optimizer tasks on a thread pool (and across MPI
/// ranks), records every evaluation in the results store as it finishes, serves recorded
/// evaluations back on --resume, then validates the top K finalists and names the best one.
///
/// Determinism (DESIGN.md "Reliability rules"): a task is one deterministic optimizer run (its
/// seed fixed by the study); its evaluations are numbered 0, 1, ... in the order the
/// optimizer asks for them. Given the same evaluation results, a task asks for the same
/// candidates in the same order. So:
/// - results are keyed and ordered by (task, index), whatever order threads or ranks finish
///   in: `--jobs 2`, 2 MPI ranks and one process give the same records;
/// - on --resume, the task is run again from its start, and each evaluation that the store
///   already holds is served from it instead of computed (the optimizer sees bit-identical
///   values: JSON numbers round-trip exactly); the first one missing is computed and appended.
///   A resumed study therefore ends with exactly the records of an uninterrupted one.
/// - finalists are the K best distinct feasible screening records in the order (objective,
///   task, index); validations are keyed (finalist rank) and served on --resume alike.
///
/// Conventions for a record's `result` (set by the task and validation functions):
/// screening: "objective" (number, lower is better) and "feasible" (bool); validation:
/// "passed" (bool). The best design is the best-ranked finalist whose validation passed.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/results_store.h"

namespace primer::study {

/// One optimizer run of a study: e.g. one primer-site combination from one start point.
struct StudyTask {
  int id = -1;               ///< 0.., the task's position in the study's task list
  std::uint64_t seed = 0;    ///< seed of the run (recorded with every evaluation)
  nlohmann::json description;  ///< what the task is (sites, start index), for the report
};

class StudyRunner;

/// What a running task uses to evaluate: it serves recorded evaluations on --resume and
/// records new ones. Each task has its own context; a context is used by one thread.
class TaskContext {
 public:
  /// Evaluation `index` of this task (0, 1, ... in the optimizer's order): the stored record
  /// if the store holds it (--resume), else `compute()`'s record — its kind, task, index and
  /// seed filled in here — appended to the store before it is returned.
  /// @throws primer::Error if indices are not asked for in order 0, 1, 2, ...
  EvaluationRecord Evaluate(int index, const std::function<EvaluationRecord()>& compute);

  /// The task this context belongs to.
  const StudyTask& task() const { return task_; }

 private:
  friend class StudyRunner;
  TaskContext(const StudyTask& task, StudyRunner* runner) : task_(task), runner_(runner) {}
  StudyTask task_;
  StudyRunner* runner_;
  int next_index_ = 0;
};

/// Runs one task: calls context->Evaluate for each evaluation. Must be deterministic given
/// the records Evaluate returns, and must not throw for a bad candidate (record it instead).
using TaskFunction = std::function<void(const StudyTask& task, TaskContext* context)>;

/// Validates one finalist (its screening record): returns the validation record (status,
/// reason, result with "passed", metrics; kind/task/index/seed are filled in by the runner).
using ValidationFunction = std::function<EvaluationRecord(const EvaluationRecord& finalist)>;

/// Where the study stands, for a progress line.
struct Progress {
  int evaluations_done = 0;     ///< screening records (served or computed) so far
  int evaluations_total = 0;    ///< the study's budget (tasks x evaluations per task)
  int validations_done = 0;
  int validations_total = 0;
  double best_objective = 0;    ///< best feasible objective so far (valid if has_best)
  bool has_best = false;
  double elapsed_s = 0;
  double remaining_s = -1;      ///< estimate, -1 if unknown
};

/// Message passing between the processes of an MPI run (study/mpi_transport.h). Rank 0 owns
/// the store; other ranks send it their records. Calls may come from several threads; the
/// implementation serializes them.
class Transport {
 public:
  virtual ~Transport() = default;
  /// This process's rank (0..size-1) and the number of processes.
  virtual int rank() const = 0;
  virtual int size() const = 0;
  /// Collective: rank 0's `text` is returned on every rank.
  virtual std::string Broadcast(const std::string& text) = 0;
  /// Rank > 0: sends one record line to rank 0.
  virtual void SendRecord(const std::string& line) = 0;
  /// Rank > 0: tells rank 0 this rank's tasks are done.
  virtual void SendDone() = 0;
  /// Rank 0: appends the record lines that have arrived to `*lines` (waiting for at least
  /// one message if `wait`) and returns how many ranks have said done so far.
  virtual int Receive(std::vector<std::string>* lines, bool wait) = 0;
};

/// How the runner schedules.
struct RunnerOptions {
  int jobs = 1;                     ///< worker threads per process, >= 1
  int top_k = 3;                    ///< finalists validated, >= 0
  int evaluations_per_task = 1;     ///< each task's evaluation budget (progress total), >= 1
  /// Finalists are distinct by this key of a screening record (one finalist per key, the
  /// best of its group); empty: the whole design (every distinct design may be a finalist).
  /// The design study groups by primer-site choice, so that the finalists compare sites.
  std::function<std::string(const EvaluationRecord&)> finalist_group;
  /// Called (from one thread at a time) after each record, for a progress line; may be empty.
  std::function<void(const Progress&)> on_progress;

  /// True if usable; otherwise false with the field, its value and the rule in `*why`.
  bool IsValid(std::string* why) const;
};

/// What a study run produced.
struct RunnerSummary {
  std::vector<EvaluationRecord> screening;    ///< every screening record, by (task, index)
  std::vector<EvaluationRecord> validations;  ///< one per finalist, by rank
  int best = -1;             ///< index into `validations` of the best design, -1 if none
  int num_served = 0;        ///< records served from the store (--resume)
  int num_computed = 0;      ///< records computed by this run
  int num_failed = 0;        ///< screening records whose status is not "ok"
  int jobs_used = 1;
  int ranks_used = 1;
  bool worker = false;       ///< true on MPI ranks > 0: they return after their tasks
  double wall_time_s = 0;
};

/// The runner. One instance per study run.
class StudyRunner {
 public:
  /// `store` must outlive the runner (null on MPI ranks > 0). `transport` may be null (one
  /// process). Collective on MPI: rank 0's stored records are broadcast to every rank here.
  /// @throws primer::Error if options are invalid.
  StudyRunner(ResultsStore* store, RunnerOptions options, Transport* transport = nullptr);

  /// Rank 0: a record outside the tasks (kind kReference): the stored one if there is one,
  /// else compute()'s, its key and seed filled in, appended to the store.
  EvaluationRecord Extra(RecordKind kind, int task, int index, std::uint64_t seed,
                         const std::function<EvaluationRecord()>& compute);

  /// Runs every task (rank r of n runs tasks with id % n == r), then, on rank 0, validates
  /// the top K finalists. @throws primer::Error for a broken store or transport; an
  /// exception from a task function is a bug and propagates.
  RunnerSummary Run(const std::vector<StudyTask>& tasks, const TaskFunction& run_task,
                    const ValidationFunction& validate);

 private:
  friend class TaskContext;
  const EvaluationRecord* Recorded(int kind, int task, int index) const;
  void Add(EvaluationRecord record, bool computed);
  void ReportProgress();

  ResultsStore* store_;
  RunnerOptions options_;
  Transport* transport_;
  struct State;
  std::shared_ptr<State> state_;
};

/// The K best feasible screening records of `screening`, in order (objective, task, index),
/// one per group (`group` empty: per distinct design, so a design evaluated twice counts once).
std::vector<EvaluationRecord> SelectFinalists(
    const std::vector<EvaluationRecord>& screening, int top_k,
    const std::function<std::string(const EvaluationRecord&)>& group = {});

}  // namespace primer::study
