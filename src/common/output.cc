#include "common/output.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>

#include "common/error.h"

namespace primer {
namespace {

namespace fs = std::filesystem;

std::string Errno() { return std::strerror(errno); }

// Test hook (README "Outputs"): with PRIMER_TEST_KILL_AT=<phase> in the environment the
// process kills itself with SIGKILL at that phase, exactly like `kill -9` there. The tests of
// tests/cli/primer_binary_test.cc use it to prove that every phase leaves the output whole or
// absent. Phases: "file:<name>" (half of a single file's temporary written), "staged" (run
// directory staged), "write:<name>" (half of a run-directory file written), "commit" (marker
// written, before the rename), "swapped" (after the rename, before the old copy is removed).
void KillPoint(std::string_view phase) {
  const char* at = std::getenv("PRIMER_TEST_KILL_AT");
  if (at != nullptr && phase == at) ::raise(SIGKILL);
}

// KillPoint in the middle of a write: half of `content` is written first.
bool WriteAllWithKillPoint(int fd, std::string_view content, std::string_view phase);

// What a non-regular file is, in words.
std::string KindOf(const fs::file_status& status) {
  switch (status.type()) {
    case fs::file_type::directory:
      return "a directory";
    case fs::file_type::character:
      return "a character device";
    case fs::file_type::block:
      return "a block device";
    case fs::file_type::fifo:
      return "a FIFO (named pipe)";
    case fs::file_type::socket:
      return "a socket";
    case fs::file_type::symlink:
      return "a symlink";
    default:
      return "not a regular file";
  }
}

// `path` without trailing '/' (but "/" stays "/").
std::string StripTrailingSlashes(std::string path) {
  while (path.size() > 1 && path.back() == '/') path.pop_back();
  return path;
}

// The process's umask, read without changing it (Linux /proc/self/status) so that a thread
// creating a file meanwhile is not affected; umask() round trip only where /proc lacks it.
mode_t CurrentUmask() {
  static const mode_t mask = [] {
    std::ifstream status("/proc/self/status");
    std::string line;
    while (std::getline(status, line)) {
      if (line.rfind("Umask:", 0) == 0) {
        return static_cast<mode_t>(std::stoul(line.substr(6), nullptr, 8));
      }
    }
    const mode_t m = ::umask(022);
    ::umask(m);
    return m;
  }();
  return mask;
}

// Writes all of `content` to `fd` and flushes it to disk; false with errno set on failure.
bool WriteAll(int fd, std::string_view content) {
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  return ::fsync(fd) == 0;
}

bool WriteAllWithKillPoint(int fd, std::string_view content, std::string_view phase) {
  const char* at = std::getenv("PRIMER_TEST_KILL_AT");
  if (at != nullptr && phase == at) {
    if (!WriteAll(fd, content.substr(0, content.size() / 2))) return false;
    ::raise(SIGKILL);
  }
  return WriteAll(fd, content);
}

void SyncDirectory(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

// ".<file name of path>": the start of every helper file that belongs to `path`. (Built by
// appending: GCC 12 warns falsely (-Wrestrict) on "." + std::string.)
std::string HiddenBase(const fs::path& path) {
  std::string base(1, '.');
  base += path.filename().string();
  return base;
}

// True if the process `pid` no longer exists.
bool ProcessGone(long pid) {
  return pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;
}

// Removes entries of `dir` named `<prefix><pid>-...` whose process is gone, or all of them
// when `any_pid` (the caller holds the lock that their writers held).
void RemoveLeftovers(const fs::path& dir, const std::string& prefix, bool any_pid) {
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    char* stop = nullptr;
    const long pid = std::strtol(name.c_str() + prefix.size(), &stop, 10);
    if (stop == nullptr || *stop != '-') continue;
    if (any_pid || ProcessGone(pid)) {
      std::error_code ignored;
      fs::remove_all(it->path(), ignored);
    }
  }
}

// Checks that `real` (already resolved) may be replaced by a regular file and that its
// directory is usable; `what` starts every message.
void CheckFileTarget(const std::string& what, const fs::path& real) {
  std::error_code ec;
  const fs::file_status status = fs::status(real, ec);
  if (fs::exists(status)) {
    PRIMER_THROW_UNLESS(fs::is_regular_file(status), what, ": it exists and is ", KindOf(status),
                        "; primer writes only regular files (to discard an output, leave "
                        "its option out)");
  }
  const fs::path parent = real.parent_path();
  if (!fs::exists(parent, ec)) {
    fs::create_directories(parent, ec);
    PRIMER_THROW_UNLESS(!ec, what, ": cannot create its directory '", parent.string(),
                        "': ", ec.message());
  }
  PRIMER_THROW_UNLESS(fs::is_directory(parent, ec), what, ": '", parent.string(),
                      "' is not a directory");
  PRIMER_THROW_UNLESS(::access(parent.c_str(), W_OK | X_OK) == 0, what, ": its directory '",
                      parent.string(), "' is not writable: ", Errno());
}

bool Inside(const std::string& path, const std::string& dir) {
  if (dir == "/") return true;
  return path.size() > dir.size() && path.compare(0, dir.size(), dir) == 0 &&
         path[dir.size()] == '/';
}

}  // namespace

std::optional<FileIdentity> IdentityOf(const std::string& path) {
  struct stat st {};
  if (path.empty() || ::stat(path.c_str(), &st) != 0) return std::nullopt;
  return FileIdentity{static_cast<std::uint64_t>(st.st_dev), static_cast<std::uint64_t>(st.st_ino)};
}

std::string ResolveOutputPath(const std::string& path) {
  PRIMER_THROW_UNLESS(!path.empty(), "an output path is empty");
  std::error_code ec;
  const fs::path given = fs::absolute(StripTrailingSlashes(path), ec);
  PRIMER_THROW_UNLESS(!ec, "cannot use output '", path, "': ", ec.message());
  const fs::file_status link = fs::symlink_status(given, ec);
  if (fs::is_symlink(link)) {
    const fs::path real = fs::canonical(given, ec);
    PRIMER_THROW_UNLESS(!ec, "cannot use output '", path,
                        "': it is a symlink to a missing or unreachable file (", ec.message(), ")");
    return real.string();
  }
  const fs::path normal = fs::weakly_canonical(given, ec);
  PRIMER_THROW_UNLESS(!ec, "cannot use output '", path, "': ", ec.message());
  return StripTrailingSlashes(normal.string());
}

void CheckOutputFile(const std::string& path, std::string_view option) {
  const std::string what = std::string(option) + " '" + path + "'";
  const fs::path real = ResolveOutputPath(path);
  PRIMER_THROW_UNLESS(!real.filename().empty() && real != "/", what, ": not a file name");
  CheckFileTarget(what, real);
}

void WriteFileAtomically(const std::string& path, std::string_view content) {
  const std::string what = "cannot write '" + path + "'";
  const fs::path real = ResolveOutputPath(path);
  PRIMER_THROW_UNLESS(!real.filename().empty() && real != "/", what, ": not a file name");
  CheckFileTarget(what, real);
  const fs::path dir = real.parent_path();
  const std::string prefix = HiddenBase(real) + ".primer-tmp-";
  RemoveLeftovers(dir, prefix, /*any_pid=*/false);

  std::string temporary =
      (dir / (prefix + std::to_string(static_cast<long>(::getpid())) + "-XXXXXX")).string();
  const int fd = ::mkostemp(temporary.data(), O_CLOEXEC);
  PRIMER_THROW_UNLESS(fd >= 0, what, ": cannot create a temporary file in '", dir.string(),
                      "': ", Errno());
  ::fchmod(fd, 0666 & ~CurrentUmask());
  const bool written = WriteAllWithKillPoint(fd, content, "file:" + real.filename().string());
  const std::string write_error = written ? std::string() : Errno();
  const bool closed = ::close(fd) == 0;
  if (!written || !closed) {
    ::unlink(temporary.c_str());
    PRIMER_THROW(what, ": ", written ? "close failed" : write_error.c_str());
  }
  // The target may have changed since the check: never rename over a non-regular file.
  struct stat st {};
  if (::lstat(real.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    ::unlink(temporary.c_str());
    PRIMER_THROW(what, ": it is no longer a regular file");
  }
  if (::rename(temporary.c_str(), real.c_str()) != 0) {
    const std::string reason = Errno();
    ::unlink(temporary.c_str());
    PRIMER_THROW(what, ": ", reason);
  }
  SyncDirectory(dir.string());
}

// ---------------------------------------------------------------------------------------------

void OutputPlan::AddInput(const std::string& path) {
  const std::optional<FileIdentity> id = IdentityOf(path);
  if (!id) return;
  std::error_code ec;
  const fs::path resolved = fs::canonical(path, ec);
  input_paths_.push_back(path);
  input_ids_.push_back(*id);
  input_resolved_.push_back(ec ? path : resolved.string());
}

void OutputPlan::AddOutputFile(const std::string& path, std::string_view option) {
  const std::string what = std::string(option) + " '" + path + "'";
  CheckOutputFile(path, option);
  const std::string real = ResolveOutputPath(path);
  const std::optional<FileIdentity> id = IdentityOf(real);
  for (std::size_t i = 0; i < input_ids_.size(); ++i) {
    PRIMER_THROW_UNLESS(!(id && *id == input_ids_[i]) && real != input_resolved_[i], what,
                        " is the same file as the input '", input_paths_[i],
                        "', which it would overwrite; write the output elsewhere");
  }
  for (const Output& o : outputs_) {
    if (o.directory) {
      PRIMER_THROW_UNLESS(!Inside(real, o.resolved), what, " lies inside the output directory ",
                          o.option, ", which is replaced as a whole");
      continue;
    }
    PRIMER_THROW_UNLESS(real != o.resolved && !(id && id == IdentityOf(o.resolved)), what,
                        " is the same file as ", o.option, "; give each output its own file");
  }
  outputs_.push_back({real, std::string(option), false});
}

void OutputPlan::AddOutputDirectory(const std::string& path, std::string_view option) {
  const std::string what = std::string(option) + " '" + path + "'";
  const std::string real = ResolveOutputPath(path);
  PRIMER_THROW_UNLESS(real != "/", what, ": cannot replace the root directory");
  std::error_code ec;
  const fs::file_status status = fs::status(real, ec);
  PRIMER_THROW_UNLESS(!fs::exists(status) || fs::is_directory(status), what, ": it exists and is ",
                      KindOf(status), ", not a directory");
  for (std::size_t i = 0; i < input_ids_.size(); ++i) {
    PRIMER_THROW_UNLESS(!Inside(input_resolved_[i], real) && input_resolved_[i] != real, what,
                        " holds the input '", input_paths_[i],
                        "'; the output directory is replaced as a whole, so keep inputs "
                        "outside it");
  }
  if (fs::is_directory(status) && !input_ids_.empty()) {
    // Hard links: compare every file in it with the inputs (a bounded scan).
    int seen = 0;
    for (fs::recursive_directory_iterator it(real, ec), end; !ec && it != end && seen < 10000;
         it.increment(ec), ++seen) {
      if (!it->is_regular_file(ec)) continue;
      const std::optional<FileIdentity> id = IdentityOf(it->path().string());
      for (std::size_t i = 0; i < input_ids_.size(); ++i) {
        PRIMER_THROW_UNLESS(!(id && *id == input_ids_[i]), what, " holds '", it->path().string(),
                            "', the same file as the input '", input_paths_[i],
                            "'; keep inputs outside the output directory");
      }
    }
  }
  for (const Output& o : outputs_) {
    PRIMER_THROW_UNLESS(o.resolved != real && !Inside(o.resolved, real) &&
                            !(o.directory && Inside(real, o.resolved)),
                        what, " overlaps the output ", o.option,
                        "; give each output its own place");
  }
  outputs_.push_back({real, std::string(option), true});
}

// ---------------------------------------------------------------------------------------------

RunDirectory::RunDirectory(const std::string& target, std::string command,
                           std::vector<std::string> file_names, OutputPlan* plan,
                           std::string_view option)
    : command_(std::move(command)), file_names_(std::move(file_names)) {
  const std::string what = std::string(option) + " '" + target + "'";
  if (plan != nullptr) plan->AddOutputDirectory(target, option);
  target_ = ResolveOutputPath(target);
  const fs::path real(target_);
  PRIMER_THROW_UNLESS(real != "/" && !real.filename().empty(), what,
                      ": not a directory name that can be replaced");
  std::error_code ec;
  const fs::file_status status = fs::status(real, ec);
  PRIMER_THROW_UNLESS(!fs::exists(status) || fs::is_directory(status), what, ": it exists and is ",
                      KindOf(status), ", not a directory");
  const fs::path parent = real.parent_path();
  fs::create_directories(parent, ec);
  PRIMER_THROW_UNLESS(!ec, what, ": cannot create '", parent.string(), "': ", ec.message());
  PRIMER_THROW_UNLESS(::access(parent.c_str(), W_OK | X_OK) == 0, what, ": its parent '",
                      parent.string(), "' is not writable: ", Errno());

  const std::string base = HiddenBase(real);
  const std::string lock_path = (parent / (base + ".primer-lock")).string();
  lock_fd_ = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  PRIMER_THROW_UNLESS(lock_fd_ >= 0, what, ": cannot create the lock file '", lock_path,
                      "': ", Errno());
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    PRIMER_THROW(what, ": another primer run is writing this directory now (it holds '", lock_path,
                 "'); wait for it to finish or choose another ", option);
  }
  // From here on a throw leaves the constructor, so the destructor will not run: release the
  // lock here, or a later run in this process would find the target locked.
  try {
    // We hold the lock: whatever staging or swapped-out directory exists for this target was
    // left by a run that was killed. A target missing beside a swapped-out copy (a kill in the
    // middle of a non-atomic swap) is put back first.
    const std::string old_prefix = base + ".primer-old-";
    if (!fs::exists(real, ec)) {
      for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
        if (it->path().filename().string().compare(0, old_prefix.size(), old_prefix) == 0) {
          fs::rename(it->path(), real, ec);
          break;
        }
      }
    }
    RemoveLeftovers(parent, base + ".primer-staging-", /*any_pid=*/true);
    RemoveLeftovers(parent, old_prefix, /*any_pid=*/true);

    // An existing target is replaced as a whole: only if it holds nothing but our files.
    if (fs::is_directory(real, ec)) {
      std::set<std::string> allowed(file_names_.begin(), file_names_.end());
      allowed.insert(kMarkerName);
      std::ifstream marker(real / kMarkerName);
      std::string line;
      bool in_files = false;
      while (std::getline(marker, line)) {
        if (in_files && !line.empty()) allowed.insert(line);
        if (line == "files:") in_files = true;
      }
      for (fs::directory_iterator it(real, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        PRIMER_THROW_UNLESS(allowed.count(name) != 0, what, " exists and holds '", name,
                            "', which primer ", command_,
                            " did not write; the directory is replaced as a whole, so give a "
                            "new or empty directory (or remove it)");
      }
      PRIMER_THROW_UNLESS(!ec, what, ": cannot list it: ", ec.message());
    }

    std::string staging = (parent / (base + ".primer-staging-" +
                                     std::to_string(static_cast<long>(::getpid())) + "-XXXXXX"))
                              .string();
    PRIMER_THROW_UNLESS(::mkdtemp(staging.data()) != nullptr, what,
                        ": cannot create a staging directory in '", parent.string(), "': ", Errno());
    staging_ = staging;
    ::chmod(staging_.c_str(), 0777 & ~CurrentUmask());
    KillPoint("staged");
  } catch (...) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw;
  }
}

RunDirectory::~RunDirectory() {
  if (!committed_ && !staging_.empty()) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

std::string RunDirectory::PathOf(std::string_view name) const {
  return (fs::path(staging_) / name).string();
}

void RunDirectory::Write(std::string_view name, std::string_view content) {
  PRIMER_DEMAND(!committed_);
  PRIMER_DEMAND(!name.empty() && name.find('/') == std::string_view::npos);
  const std::string path = PathOf(name);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0666);
  PRIMER_THROW_UNLESS(fd >= 0, "cannot write '", (fs::path(target_) / name).string(),
                      "': ", Errno());
  const bool written = WriteAllWithKillPoint(fd, content, "write:" + std::string(name));
  const std::string reason = written ? std::string() : Errno();
  const bool closed = ::close(fd) == 0;
  PRIMER_THROW_UNLESS(written && closed, "cannot write '", (fs::path(target_) / name).string(),
                      "': ", written ? "close failed" : reason);
}

void RunDirectory::Commit() {
  PRIMER_DEMAND(!committed_);
  std::ostringstream marker;
  marker << "primer run directory: written whole by one run of 'primer " << command_
         << "'\npid: " << ::getpid() << "\nfiles:\n";
  std::vector<std::string> present;
  std::error_code ec;
  for (fs::directory_iterator it(staging_, ec), end; !ec && it != end; it.increment(ec)) {
    present.push_back(it->path().filename().string());
  }
  std::sort(present.begin(), present.end());
  for (const std::string& name : present) marker << name << "\n";
  Write(kMarkerName, marker.str());
  SyncDirectory(staging_);
  KillPoint("commit");

  const fs::path real(target_);
  const std::string what = "cannot write '" + target_ + "'";
  if (fs::exists(real, ec)) {
    // Linux: swap the two directories in one step; the old one then sits at staging_.
    if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) != 0) {
      PRIMER_THROW_UNLESS(errno == EINVAL || errno == ENOSYS, what, ": ", Errno());
      // No atomic exchange on this file system: move the old one aside (a kill now is
      // repaired by the next run, which puts it back), then move the new one in.
      const std::string old =
          (real.parent_path() / (HiddenBase(real) + ".primer-old-" +
                                 std::to_string(static_cast<long>(::getpid())) + "-0"))
              .string();
      PRIMER_THROW_UNLESS(::rename(target_.c_str(), old.c_str()) == 0, what, ": ", Errno());
      if (::rename(staging_.c_str(), target_.c_str()) != 0) {
        const std::string reason = Errno();
        ::rename(old.c_str(), target_.c_str());
        PRIMER_THROW(what, ": ", reason);
      }
      committed_ = true;
      fs::remove_all(old, ec);
    } else {
      committed_ = true;
      KillPoint("swapped");
      fs::remove_all(staging_, ec);  // the previous result
    }
  } else {
    PRIMER_THROW_UNLESS(::rename(staging_.c_str(), target_.c_str()) == 0, what, ": ", Errno());
    committed_ = true;
  }
  SyncDirectory(real.parent_path().string());
}

}  // namespace primer
