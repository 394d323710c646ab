#include "study/runner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "common/error.h"

namespace primer::study {

namespace {

using Key = std::tuple<int, int, int>;

double Objective(const EvaluationRecord& r) {
  const auto it = r.result.find("objective");
  return it != r.result.end() && it->is_number() ? it->get<double>() : 0.0;
}

bool Feasible(const EvaluationRecord& r) {
  if (r.kind != RecordKind::kScreening || r.status != "ok") return false;
  const auto f = r.result.find("feasible");
  const auto o = r.result.find("objective");
  return f != r.result.end() && f->is_boolean() && f->get<bool>() && o != r.result.end() &&
         o->is_number();
}

bool Passed(const EvaluationRecord& r) {
  const auto it = r.result.find("passed");
  return r.status == "ok" && it != r.result.end() && it->is_boolean() && it->get<bool>();
}

// Runs body(i) for i in [0, n) on `jobs` threads; rethrows the first exception.
void ParallelFor(int n, int jobs, const std::function<void(int)>& body) {
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    for (int i = next++; i < n; i = next++) {
      try {
        body(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next = n;  // stop handing out work
      }
    }
  };
  const int threads = std::max(1, std::min(jobs, n));
  if (threads == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (std::thread& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace

bool RunnerOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (jobs < 1) {
    s << "jobs = " << jobs << ", must be >= 1";
  } else if (top_k < 0) {
    s << "top_k = " << top_k << ", must be >= 0";
  } else if (evaluations_per_task < 1) {
    s << "evaluations_per_task = " << evaluations_per_task << ", must be >= 1";
  } else {
    return true;
  }
  if (why != nullptr) *why = s.str();
  return false;
}

std::vector<EvaluationRecord> SelectFinalists(
    const std::vector<EvaluationRecord>& screening, int top_k,
    const std::function<std::string(const EvaluationRecord&)>& group) {
  std::vector<const EvaluationRecord*> feasible;
  for (const EvaluationRecord& r : screening) {
    if (Feasible(r)) feasible.push_back(&r);
  }
  std::stable_sort(feasible.begin(), feasible.end(), [](const auto* a, const auto* b) {
    const double oa = Objective(*a), ob = Objective(*b);
    if (oa != ob) return oa < ob;
    return std::make_pair(a->task, a->index) < std::make_pair(b->task, b->index);
  });
  std::vector<EvaluationRecord> finalists;
  std::vector<std::string> groups;
  for (const EvaluationRecord* r : feasible) {
    if (static_cast<int>(finalists.size()) >= top_k) break;
    const std::string key = group ? group(*r) : r->design.dump();
    if (std::find(groups.begin(), groups.end(), key) != groups.end()) continue;
    groups.push_back(key);
    finalists.push_back(*r);
  }
  return finalists;
}

struct StudyRunner::State {
  std::mutex mutex;
  std::map<Key, EvaluationRecord> recorded;  // from the store (--resume)
  std::map<Key, EvaluationRecord> results;   // everything this run knows, by key
  int num_loaded = 0;
  int num_computed = 0;
  int screening_done = 0;
  int validations_done = 0;
  int screening_total = 0;
  int validations_total = 0;
  bool has_best = false;
  double best = 0;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  std::mutex progress_mutex;
};

StudyRunner::StudyRunner(ResultsStore* store, RunnerOptions options, Transport* transport)
    : store_(store), options_(std::move(options)), transport_(transport),
      state_(std::make_shared<State>()) {
  std::string why;
  PRIMER_THROW_UNLESS(options_.IsValid(&why), "StudyRunner: ", why);
  PRIMER_THROW_UNLESS(store_ != nullptr || (transport_ != nullptr && transport_->rank() > 0),
                      "StudyRunner: rank 0 needs a results store");
  const int rank = transport_ != nullptr ? transport_->rank() : 0;
  const int size = transport_ != nullptr ? transport_->size() : 1;
  // The records already stored, on every rank (rank 0 read them; the others get them).
  std::vector<EvaluationRecord> loaded;
  if (store_ != nullptr) loaded = store_->loaded();
  if (size > 1) {
    std::string text;
    if (rank == 0) {
      for (const EvaluationRecord& r : loaded) text += RecordToJson(r).dump() + "\n";
    }
    text = transport_->Broadcast(text);
    if (rank > 0) {
      std::istringstream lines(text);
      std::string line;
      while (std::getline(lines, line)) {
        loaded.push_back(RecordFromJson(nlohmann::json::parse(line), "broadcast record"));
      }
    }
  }
  for (const EvaluationRecord& r : loaded) {
    state_->recorded[r.Key()] = r;
    if (rank == 0) state_->results[r.Key()] = r;
  }
  state_->num_loaded = static_cast<int>(loaded.size());
}

EvaluationRecord StudyRunner::Extra(RecordKind kind, int task, int index, std::uint64_t seed,
                                    const std::function<EvaluationRecord()>& compute) {
  PRIMER_THROW_UNLESS(store_ != nullptr, "StudyRunner::Extra: rank 0 only");
  const EvaluationRecord* stored = Recorded(static_cast<int>(kind), task, index);
  if (stored != nullptr) return *stored;
  EvaluationRecord record = compute();
  record.kind = kind;
  record.task = task;
  record.index = index;
  record.seed = seed;
  store_->Append(record);
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    ++state_->num_computed;
    state_->results[record.Key()] = record;
  }
  return record;
}

const EvaluationRecord* StudyRunner::Recorded(int kind, int task, int index) const {
  const auto it = state_->recorded.find({kind, task, index});
  return it == state_->recorded.end() ? nullptr : &it->second;
}

EvaluationRecord TaskContext::Evaluate(int index,
                                       const std::function<EvaluationRecord()>& compute) {
  PRIMER_THROW_UNLESS(index == next_index_, "study task ", task_.id, ": evaluation ", index,
                      " asked for, expected ", next_index_, " (indices run 0, 1, 2, ...)");
  ++next_index_;
  const EvaluationRecord* stored =
      runner_->Recorded(static_cast<int>(RecordKind::kScreening), task_.id, index);
  if (stored != nullptr) {
    runner_->Add(*stored, /*computed=*/false);
    return *stored;
  }
  EvaluationRecord record = compute();
  record.kind = RecordKind::kScreening;
  record.task = task_.id;
  record.index = index;
  record.seed = task_.seed;
  runner_->Add(record, /*computed=*/true);
  return record;
}

void StudyRunner::Add(EvaluationRecord record, bool computed) {
  if (computed) {
    // Written before anyone sees it: a finished evaluation is on disk (or on its way to rank
    // 0) before the optimizer moves on.
    if (store_ != nullptr) {
      store_->Append(record);
    } else {
      transport_->SendRecord(RecordToJson(record).dump());
    }
  }
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    const Key key = record.Key();
    const bool is_new = state_->results.count(key) == 0 || computed;
    if (computed) ++state_->num_computed;
    if (record.kind == RecordKind::kScreening) {
      if (Feasible(record) && (!state_->has_best || Objective(record) < state_->best)) {
        state_->best = Objective(record);
        state_->has_best = true;
      }
      ++state_->screening_done;
    } else {
      ++state_->validations_done;
    }
    if (is_new) state_->results[key] = std::move(record);
  }
  ReportProgress();
}

void StudyRunner::ReportProgress() {
  if (!options_.on_progress) return;
  Progress p;
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    p.evaluations_done = state_->screening_done;
    p.evaluations_total = state_->screening_total;
    p.validations_done = state_->validations_done;
    p.validations_total = state_->validations_total;
    p.best_objective = state_->best;
    p.has_best = state_->has_best;
    p.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                state_->start).count();
    const int done = p.evaluations_done + p.validations_done;
    const int total = p.evaluations_total + p.validations_total;
    if (state_->num_computed > 0 && total > done) {
      // Validations cost far more than screenings; the estimate counts them alike until the
      // validations start, then it is their own rate.
      p.remaining_s = p.elapsed_s / state_->num_computed * (total - done);
    }
  }
  std::lock_guard<std::mutex> lock(state_->progress_mutex);
  options_.on_progress(p);
}

RunnerSummary StudyRunner::Run(const std::vector<StudyTask>& tasks, const TaskFunction& run_task,
                               const ValidationFunction& validate) {
  const int rank = transport_ != nullptr ? transport_->rank() : 0;
  const int size = transport_ != nullptr ? transport_->size() : 1;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    PRIMER_THROW_UNLESS(tasks[i].id == static_cast<int>(i), "StudyRunner: task ", i,
                        " has id ", tasks[i].id, "; ids must be 0, 1, 2, ... in order");
  }

  state_->screening_total = static_cast<int>(tasks.size()) * options_.evaluations_per_task;

  // This rank's tasks: id % size == rank, a fixed assignment (results do not depend on it).
  std::vector<int> mine;
  for (const StudyTask& t : tasks) {
    if (t.id % size == rank) mine.push_back(t.id);
  }

  // Rank 0 receives the other ranks' records while it runs its own tasks.
  std::exception_ptr receive_error;
  std::thread receiver;
  if (rank == 0 && size > 1) {
    receiver = std::thread([&] {
      try {
        int done = 0;
        while (done < size - 1) {
          std::vector<std::string> lines;
          done = transport_->Receive(&lines, /*wait=*/true);
          for (const std::string& line : lines) {
            Add(RecordFromJson(nlohmann::json::parse(line), "record from an MPI rank"),
                /*computed=*/true);
          }
        }
      } catch (...) {
        receive_error = std::current_exception();
      }
    });
  }
  std::exception_ptr task_error;
  try {
    ParallelFor(static_cast<int>(mine.size()), options_.jobs, [&](int i) {
      TaskContext context(tasks[mine[i]], this);
      run_task(tasks[mine[i]], &context);
    });
  } catch (...) {
    task_error = std::current_exception();
  }
  if (rank > 0) transport_->SendDone();
  if (receiver.joinable()) receiver.join();
  if (task_error) std::rethrow_exception(task_error);
  if (receive_error) std::rethrow_exception(receive_error);

  RunnerSummary summary;
  summary.jobs_used = options_.jobs;
  summary.ranks_used = size;
  if (rank > 0) {
    summary.worker = true;
    return summary;
  }
  for (const auto& [key, record] : state_->results) {
    if (record.kind == RecordKind::kScreening) summary.screening.push_back(record);
  }

  // Validation of the finalists, on rank 0.
  const std::vector<EvaluationRecord> finalists =
      SelectFinalists(summary.screening, options_.top_k, options_.finalist_group);
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->validations_total = static_cast<int>(finalists.size());
  }
  summary.validations.resize(finalists.size());
  ParallelFor(static_cast<int>(finalists.size()), options_.jobs, [&](int k) {
    const EvaluationRecord* stored = Recorded(static_cast<int>(RecordKind::kValidation), k, 0);
    if (stored != nullptr) {
      PRIMER_THROW_UNLESS(stored->design == finalists[k].design, "results store: the recorded "
                          "validation of finalist ", k, " is of another design; the store "
                          "does not belong to this study");
      summary.validations[k] = *stored;
      Add(*stored, /*computed=*/false);
      return;
    }
    EvaluationRecord record = validate(finalists[k]);
    record.kind = RecordKind::kValidation;
    record.task = k;
    record.index = 0;
    record.seed = finalists[k].seed;
    record.design = finalists[k].design;
    summary.validations[k] = record;
    Add(record, /*computed=*/true);
  });
  for (std::size_t k = 0; k < summary.validations.size(); ++k) {
    if (Passed(summary.validations[k])) {
      summary.best = static_cast<int>(k);
      break;
    }
  }
  for (const EvaluationRecord& r : summary.screening) summary.num_failed += r.status != "ok";
  summary.num_served = state_->num_loaded;
  summary.num_computed = state_->num_computed;
  summary.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                      state_->start).count();
  return summary;
}

}  // namespace primer::study
