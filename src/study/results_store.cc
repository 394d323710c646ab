#include "study/results_store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <set>

#include "common/error.h"
#include "common/yaml_reader.h"

namespace primer::study {
namespace fs = std::filesystem;

namespace {

std::string Errno() { return std::strerror(errno); }

bool WriteAll(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

// Test hook (tests/study): PRIMER_TEST_KILL_AT_RECORD=N makes the N-th Append of this process
// write half of its line and then kill the process with SIGKILL, as `kill -9` mid-write would.
int KillAtRecord() {
  const char* at = std::getenv("PRIMER_TEST_KILL_AT_RECORD");
  return at == nullptr ? -1 : std::atoi(at);
}

void FsyncDirectory(const std::string& directory) {
  const int fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

const char* ToString(RecordKind kind) {
  switch (kind) {
    case RecordKind::kScreening:
      return "screening";
    case RecordKind::kValidation:
      return "validation";
    case RecordKind::kReference:
      return "reference";
  }
  return "?";
}

RecordKind RecordKindFromString(const std::string& text) {
  if (text == "screening") return RecordKind::kScreening;
  if (text == "validation") return RecordKind::kValidation;
  if (text == "reference") return RecordKind::kReference;
  PRIMER_THROW("record kind '", text, "' is not screening, validation or reference");
}

bool EvaluationRecord::operator==(const EvaluationRecord& o) const {
  return kind == o.kind && task == o.task && index == o.index && seed == o.seed &&
         status == o.status && reason == o.reason && design == o.design && result == o.result;
}

nlohmann::json RecordToJson(const EvaluationRecord& r) {
  nlohmann::json j;
  j["kind"] = ToString(r.kind);
  j["task"] = r.task;
  j["index"] = r.index;
  j["seed"] = r.seed;
  j["status"] = r.status;
  j["reason"] = r.reason;
  j["design"] = r.design;
  j["result"] = r.result;
  if (!r.timing.is_null()) j["timing"] = r.timing;
  return j;
}

EvaluationRecord RecordFromJson(const nlohmann::json& j, const std::string& what) {
  PRIMER_THROW_UNLESS(j.is_object(), what, ": a record must be a JSON object");
  static const std::set<std::string> kKeys = {"kind",   "task",   "index",  "seed", "status",
                                              "reason", "design", "result", "timing"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    PRIMER_THROW_UNLESS(kKeys.count(it.key()) != 0, what, ": unknown key '", it.key(), "'");
  }
  auto need = [&](const char* key) -> const nlohmann::json& {
    PRIMER_THROW_UNLESS(j.contains(key), what, ": key '", key, "' is missing");
    return j.at(key);
  };
  EvaluationRecord r;
  try {
    r.kind = RecordKindFromString(need("kind").get<std::string>());
    r.task = need("task").get<int>();
    r.index = need("index").get<int>();
    r.seed = need("seed").get<std::uint64_t>();
    r.status = need("status").get<std::string>();
    r.reason = need("reason").get<std::string>();
  } catch (const nlohmann::json::exception& e) {
    PRIMER_THROW(what, ": ", e.what());
  }
  r.design = need("design");
  r.result = need("result");
  if (j.contains("timing")) r.timing = j.at("timing");
  PRIMER_THROW_UNLESS(r.task >= 0 && r.index >= 0, what, ": task = ", r.task, ", index = ",
                      r.index, ", must be >= 0");
  return r;
}

const std::vector<std::string>& ResultsStore::FileNames() {
  static const std::vector<std::string> kNames = {kLogName, "best.yaml", "best_plant.yaml", "summary.json",
                                                  "report.html"};
  return kNames;
}

ResultsStore::ResultsStore(const std::string& directory, OpenMode mode,
                           const nlohmann::json& fingerprint, OutputPlan* plan,
                           std::string_view option)
    : fingerprint_(fingerprint) {
  const std::string what = std::string(option) + " '" + directory + "'";
  if (plan != nullptr) plan->AddOutputDirectory(directory, option);
  directory_ = ResolveOutputPath(directory);
  const fs::path real(directory_);
  PRIMER_THROW_UNLESS(real != "/" && !real.filename().empty(), what,
                      ": not a directory name a study can use");
  std::error_code ec;
  const fs::file_status status = fs::status(real, ec);
  PRIMER_THROW_UNLESS(!fs::exists(status) || fs::is_directory(status), what,
                      ": it exists and is not a directory");
  fs::create_directories(real.parent_path(), ec);
  PRIMER_THROW_UNLESS(!ec, what, ": cannot create its parent: ", ec.message());

  // The same lock RunDirectory takes (common/output.h), beside the directory.
  // Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on "." + std::string.
  std::string lock_name = ".";
  lock_name += real.filename().string();
  lock_name += ".primer-lock";
  const std::string lock_path = (real.parent_path() / lock_name).string();
  lock_fd_ = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  PRIMER_THROW_UNLESS(lock_fd_ >= 0, what, ": cannot create the lock file '", lock_path, "': ",
                      Errno());
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    PRIMER_THROW(what, ": another primer run is writing this directory now (it holds '",
                 lock_path, "'); wait for it to finish or choose another ", option);
  }
  try {
    std::set<std::string> ours(FileNames().begin(), FileNames().end());
    ours.insert(kMarkerName);
    std::vector<std::string> present;
    if (fs::is_directory(real, ec)) {
      for (fs::directory_iterator it(real, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        // Temporaries of WriteFileAtomically are ours too (a kill while writing an output).
        // gnuplot's working directories of a report being rendered (report/plot.h) too.
        const bool temporary = name.find(".primer-tmp-") != std::string::npos ||
                               name.rfind("primer-plot-", 0) == 0;
        if (name.rfind("primer-plot-", 0) == 0) {
          fs::remove_all(it->path(), ec);  // we hold the lock: its run was killed
          ec.clear();
          continue;
        }
        PRIMER_THROW_UNLESS(ours.count(name) != 0 || temporary, what, " holds '", name,
                            "', which primer study did not write; give a new or empty "
                            "directory (or remove it)");
        present.push_back(name);
      }
      PRIMER_THROW_UNLESS(!ec, what, ": cannot list it: ", ec.message());
    }
    const bool has_marker = fs::exists(real / kMarkerName, ec);
    PRIMER_THROW_UNLESS(present.empty() || has_marker, what,
                        " holds primer files but no study marker (", kMarkerName,
                        "); give a new or empty directory");
    if (has_marker) {
      const nlohmann::json marker = ReadMarker(directory_);
      const bool complete = marker.value("complete", false);
      if (mode == OpenMode::kFresh) {
        PRIMER_THROW_UNLESS(complete, what,
                            " holds an unfinished study; continue it with --resume, or choose "
                            "another directory (or remove it)");
        // A finished study of primer's own files is replaced by the new one.
        for (const std::string& name : present) fs::remove(real / name, ec);
      } else {
        PRIMER_THROW_UNLESS(marker.contains("study") && marker["study"] == fingerprint_, what,
                            " holds a different study (its settings differ from this study "
                            "file's); --resume continues only the same study");
        resumed_ = true;
      }
    }
    fs::create_directories(real, ec);
    PRIMER_THROW_UNLESS(!ec, what, ": cannot create it: ", ec.message());
    PRIMER_THROW_UNLESS(::access(real.c_str(), W_OK | X_OK) == 0, what, ": not writable");
    if (resumed_) LoadLog();
    const std::string log_path = PathOf(kLogName);
    log_fd_ = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0666);
    PRIMER_THROW_UNLESS(log_fd_ >= 0, what, ": cannot open '", log_path, "': ", Errno());
    WriteMarker(false);
    FsyncDirectory(directory_);
  } catch (...) {
    if (log_fd_ >= 0) ::close(log_fd_);
    ::close(lock_fd_);
    lock_fd_ = log_fd_ = -1;
    throw;
  }
}

ResultsStore::~ResultsStore() {
  if (log_fd_ >= 0) ::close(log_fd_);
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

std::string ResultsStore::PathOf(const std::string& name) const {
  return (fs::path(directory_) / name).string();
}

namespace {

// Reads a file one line at a time through a fixed buffer, so that a log of any size is never
// held whole (a study of thousands of evaluations writes hundreds of MB); only one line is.
class LineReader {
 public:
  // Opens `path` (`what` names it in messages). @throws primer::Error if it is a directory or
  // not a regular file, or cannot be opened.
  LineReader(const std::string& path, const std::string& what) : path_(path) {
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    PRIMER_THROW_UNLESS(!fs::is_directory(status), "cannot read ", what, " '", path,
                        "': it is a directory, not a file");
    PRIMER_THROW_UNLESS(!fs::exists(status) || fs::is_regular_file(status), "cannot read ", what,
                        " '", path, "': it is not a regular file");
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    PRIMER_THROW_UNLESS(fd_ >= 0, "cannot open ", what, " '", path, "': ", Errno());
  }
  ~LineReader() { ::close(fd_); }
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;

  // The next line, without its '\n', in `line`; `newline` tells whether it ended with one (only
  // the file's last line may not). False, and `line` empty, at the end of the file.
  // @throws primer::Error naming file and line if the line is longer than kMaxInputLineBytes or
  // the file cannot be read.
  bool Next(std::string* line, bool* newline) {
    line->clear();
    *newline = false;
    ++line_number_;
    while (Fill()) {
      const char* begin = buffer_.data() + pos_;
      const auto* found = static_cast<const char*>(std::memchr(begin, '\n', end_ - pos_));
      const std::size_t take = found != nullptr ? static_cast<std::size_t>(found - begin)
                                                : end_ - pos_;
      PRIMER_THROW_UNLESS(line->size() + take <= kMaxInputLineBytes, path_, ":", line_number_,
                          ": line is longer than ", kMaxInputLineBytes >> 20,
                          " MiB, the limit for one record; the store is damaged");
      line->append(begin, take);
      pos_ += take;
      if (found != nullptr) {
        ++pos_;
        *newline = true;
        return true;
      }
    }
    return !line->empty();
  }

  // True if nothing follows the lines returned so far.
  bool AtEnd() { return !Fill(); }
  // The 1-based number of the line Next() returned last.
  int line_number() const { return line_number_; }

 private:
  // Makes sure the buffer holds an unread byte; false at the end of the file.
  bool Fill() {
    if (pos_ < end_) return true;
    pos_ = end_ = 0;
    ssize_t n;
    do {
      n = ::read(fd_, buffer_.data(), buffer_.size());
    } while (n < 0 && errno == EINTR);
    PRIMER_THROW_UNLESS(n >= 0, path_, ":", line_number_, ": cannot read: ", Errno());
    end_ = static_cast<std::size_t>(n);
    return end_ > 0;
  }

  std::string path_;
  int fd_ = -1;
  std::vector<char> buffer_ = std::vector<char>(std::size_t{1} << 16);
  std::size_t pos_ = 0;  // next unread byte in buffer_
  std::size_t end_ = 0;  // bytes in buffer_
  int line_number_ = 0;
};

// Reads a log line by line; `torn` is set if the last line has no newline or does not parse.
// `parsed_bytes` is the length of the whole, parsed lines (where a torn line begins).
std::vector<EvaluationRecord> ParseLog(const std::string& path, bool* torn,
                                       std::uint64_t* parsed_bytes) {
  LineReader reader(path, "the study's evaluations");
  std::vector<EvaluationRecord> records;
  std::set<std::tuple<int, int, int>> keys;
  *torn = false;
  *parsed_bytes = 0;
  std::string line;
  bool newline = false;
  while (reader.Next(&line, &newline)) {
    const std::string where = path + ":" + std::to_string(reader.line_number());
    nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (!newline || j.is_discarded()) {
      // Only the last line may be torn (a kill mid-write); anywhere else it is damage.
      PRIMER_THROW_UNLESS(!newline || reader.AtEnd(), where,
                          ": line does not parse as JSON; the store is damaged "
                          "(only a torn last line is dropped on resume)");
      *torn = true;
      break;
    }
    EvaluationRecord record = RecordFromJson(j, where);
    PRIMER_THROW_UNLESS(keys.insert(record.Key()).second, where, ": a second record for ",
                        ToString(record.kind), " task ", record.task, " index ", record.index,
                        "; the store is damaged");
    records.push_back(std::move(record));
    *parsed_bytes += line.size() + 1;
  }
  return records;
}

}  // namespace

void ResultsStore::LoadLog() {
  const std::string path = PathOf(kLogName);
  std::error_code ec;
  if (!fs::exists(path, ec)) return;
  std::uint64_t parsed_bytes = 0;
  loaded_ = ParseLog(path, &dropped_torn_line_, &parsed_bytes);
  if (dropped_torn_line_) {
    // Cut the torn line so that the next append starts on a line of its own.
    PRIMER_THROW_UNLESS(::truncate(path.c_str(), static_cast<off_t>(parsed_bytes)) == 0,
                        path, ": cannot drop the torn last line: ", Errno());
  }
  for (const EvaluationRecord& r : loaded_) keys_[r.Key()] = true;
}

void ResultsStore::Append(const EvaluationRecord& record) {
  static std::atomic<int> appends{0};
  const std::string line = RecordToJson(record).dump() + "\n";
  std::lock_guard<std::mutex> lock(mutex_);
  PRIMER_THROW_UNLESS(keys_.emplace(record.Key(), true).second, "results store: ",
                      ToString(record.kind), " task ", record.task, " index ", record.index,
                      " is already recorded");
  const int n = ++appends;
  if (n == KillAtRecord()) {
    WriteAll(log_fd_, line.data(), line.size() / 2);
    ::fsync(log_fd_);
    ::raise(SIGKILL);
  }
  PRIMER_THROW_UNLESS(WriteAll(log_fd_, line.data(), line.size()) && ::fsync(log_fd_) == 0,
                      PathOf(kLogName), ": cannot append a record: ", Errno());
}

void ResultsStore::WriteOutput(const std::string& name, std::string_view content) {
  WriteFileAtomically(PathOf(name), content);
}

void ResultsStore::WriteMarker(bool complete) {
  nlohmann::json marker;
  marker["command"] = "study";
  marker["complete"] = complete;
  marker["study"] = fingerprint_;
  WriteFileAtomically(PathOf(kMarkerName), marker.dump(1) + "\n");
}

void ResultsStore::MarkComplete() { WriteMarker(true); }

std::vector<EvaluationRecord> ReadLog(const std::string& directory) {
  const std::string path = (fs::path(directory) / ResultsStore::kLogName).string();
  bool torn = false;
  std::uint64_t parsed_bytes = 0;
  return ParseLog(path, &torn, &parsed_bytes);
}

nlohmann::json ReadMarker(const std::string& directory) {
  const std::string path = (fs::path(directory) / ResultsStore::kMarkerName).string();
  const std::string text = ReadTextFile(path, "the study marker");
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  PRIMER_THROW_UNLESS(j.is_object(), path, ": the study marker does not parse");
  return j;
}

}  // namespace primer::study
