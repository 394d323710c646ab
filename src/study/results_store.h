#pragma once

/// @file
/// The results store of a design study: the study directory DIR and its append-only log
/// `DIR/evaluations.jsonl`, one JSON object per line, one line per finished evaluation.
///
/// Rules (DESIGN.md "Reliability rules"):
/// - Each record is written with one write(2) of the whole line (O_APPEND) and fsync'ed before
///   Append() returns, so a finished evaluation survives a crash or `kill -9`.
/// - A kill in the middle of a write leaves at most one torn last line (no trailing newline,
///   or text that does not parse). Opening the store for --resume detects it, reports it in
///   `dropped_torn_line()`, and truncates the file back to the last whole line; the evaluation
///   is then computed again. A line that does not parse anywhere else (or a duplicate key) is
///   damage, not a kill: the store refuses to open (primer::Error).
/// - The log is read one line at a time, never whole, so it has no size limit (a long study
///   writes hundreds of MB; the 16 MiB limit of whole-file inputs does not apply). A line longer
///   than kMaxInputLineBytes (16 MiB, common/output.h) is no record but damage: refused, naming
///   the file and the line.
/// - The directory is locked while a study runs: `.<name>.primer-lock` beside it, the same
///   flock the output layer's RunDirectory takes (common/output.h), so a second `primer study`
///   (or any other command) into the same directory fails at once. The kernel releases it when
///   the process dies.
/// - A study directory is appended to, so it is not staged and swapped like a RunDirectory.
///   Its marker `DIR/.primer-study` (written atomically) holds the study's fingerprint (the
///   canonical JSON of its settings) and whether the study finished (`complete`).
///   - Fresh run (no --resume): DIR must not exist, be empty, or hold a *complete* study of
///     primer's files only (then those files are removed and the study starts over). An
///     unfinished study is refused ("use --resume"); so is a directory holding other files.
///   - --resume: DIR must hold a study with the same fingerprint (a different study file is
///     refused); its records are loaded and served to the optimizer, and new ones appended.
///     --resume into a missing or empty DIR starts a fresh study.
/// - Final outputs (best.yaml, summary.json, report.html) are written with
///   WriteFileAtomically, then the marker is rewritten with `complete: true`.

#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/output.h"

namespace primer::study {

/// What an evaluation record is: a screening evaluation inside an optimizer task, the
/// closed-loop validation of a finalist, or a reference design's evaluation (the paper's
/// sites: index 0 its screening, 1 its validation).
enum class RecordKind { kScreening, kValidation, kReference };
/// "screening" / "validation" / "reference".
const char* ToString(RecordKind kind);
/// @throws primer::Error for another text.
RecordKind RecordKindFromString(const std::string& text);

/// One line of evaluations.jsonl. `design` and `result` are the design layer's own JSON (the
/// candidate; objective, constraint values, figures of merit, validation metrics).
struct EvaluationRecord {
  RecordKind kind = RecordKind::kScreening;
  int task = -1;           ///< task id (screening) or finalist rank 0.. (validation)
  int index = -1;          ///< evaluation index within the task (0..); 0 for a validation
  std::uint64_t seed = 0;  ///< the task's seed
  std::string status;      ///< "ok", or the failure's status name
  std::string reason;      ///< why it failed ("" for ok)
  nlohmann::json design;   ///< the candidate evaluated
  nlohmann::json result;   ///< what the evaluation found
  /// Wall-clock data (solve times): recorded for the report, but not part of what makes two
  /// runs "the same" (operator== ignores it).
  nlohmann::json timing;

  /// Equal in everything but `timing`.
  bool operator==(const EvaluationRecord& other) const;
  /// (kind, task, index): the record's key, unique in a store.
  std::tuple<int, int, int> Key() const { return {static_cast<int>(kind), task, index}; }
};

/// The record as one JSON object (the line's text, without the newline).
nlohmann::json RecordToJson(const EvaluationRecord& record);
/// @throws primer::Error naming `what` and the missing or malformed key.
EvaluationRecord RecordFromJson(const nlohmann::json& json, const std::string& what);

/// How a study directory is opened.
enum class OpenMode { kFresh, kResume };

/// The study directory and its log. Thread-safe: Append() may be called from many threads.
class ResultsStore {
 public:
  /// Opens (creating if needed) and locks `directory` (see the file comment for the fresh /
  /// resume rules). `fingerprint` is the study's canonical settings. `plan` (if not null)
  /// checks the directory against the run's inputs first.
  /// @throws primer::Error (exit 2) naming `option`, the path and the reason.
  ResultsStore(const std::string& directory, OpenMode mode, const nlohmann::json& fingerprint,
               OutputPlan* plan = nullptr, std::string_view option = "--out");
  ~ResultsStore();
  ResultsStore(const ResultsStore&) = delete;
  ResultsStore& operator=(const ResultsStore&) = delete;

  /// The records loaded on --resume, in file order.
  const std::vector<EvaluationRecord>& loaded() const { return loaded_; }
  /// True if --resume found a torn last line (a kill mid-write) and dropped it.
  bool dropped_torn_line() const { return dropped_torn_line_; }
  /// True if --resume found an existing study (records or not).
  bool resumed() const { return resumed_; }

  /// Appends one record and flushes it to disk (fsync) before returning.
  /// @throws primer::Error if the key is already stored or the write fails.
  void Append(const EvaluationRecord& record);

  /// Writes DIR/name atomically (WriteFileAtomically).
  void WriteOutput(const std::string& name, std::string_view content);
  /// Marks the study complete (after its outputs are written).
  void MarkComplete();

  /// The resolved study directory.
  const std::string& directory() const { return directory_; }
  /// DIR/name.
  std::string PathOf(const std::string& name) const;

  /// The files a study writes in its directory (the marker aside).
  static const std::vector<std::string>& FileNames();
  /// The marker file's name.
  static constexpr const char* kMarkerName = ".primer-study";
  /// The log's name.
  static constexpr const char* kLogName = "evaluations.jsonl";

 private:
  void WriteMarker(bool complete);
  void LoadLog();

  std::string directory_;
  nlohmann::json fingerprint_;
  int lock_fd_ = -1;
  int log_fd_ = -1;
  bool resumed_ = false;
  bool dropped_torn_line_ = false;
  std::vector<EvaluationRecord> loaded_;
  std::mutex mutex_;
  std::map<std::tuple<int, int, int>, bool> keys_;
};

/// Reads a study directory's log without locking or changing it (`primer report`), line by
/// line (any size): whole lines only; a torn last line is skipped.
/// @throws primer::Error if it is missing or damaged, naming the file and the line.
std::vector<EvaluationRecord> ReadLog(const std::string& directory);

/// Reads a study directory's marker (`primer report`). @throws primer::Error if missing.
nlohmann::json ReadMarker(const std::string& directory);

}  // namespace primer::study
