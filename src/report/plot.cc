#include "report/plot.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "common/error.h"

extern char** environ;

namespace primer::report {
namespace {

namespace fs = std::filesystem;

// gnuplot's stderr is kept up to this size (the tail, where the error is).
constexpr std::size_t kMaxMessageBytes = 4096;
// How much of stderr goes into a failure reason.
constexpr std::size_t kMaxReasonMessageBytes = 600;

// Shortest round-trip text, independent of the C locale (gnuplot reads '.' decimals).
std::string Number(double value) {
  if (!std::isfinite(value)) return "NaN";
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

bool AllFiniteIncreasing(const std::vector<double>& v) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) return false;
    if (i > 0 && !(v[i] > v[i - 1])) return false;
  }
  return true;
}

bool SetWhy(std::string* why, const std::string& text) {
  if (why != nullptr) *why = text;
  return false;
}

bool RangeValid(const std::optional<std::pair<double, double>>& range, const char* name,
                std::string* why) {
  if (!range) return true;
  if (!std::isfinite(range->first) || !std::isfinite(range->second) ||
      !(range->first < range->second)) {
    return SetWhy(why, internal::Concatenate("Plot: ", name, " = [", range->first, ", ",
                                             range->second, "], must be finite with min < max"));
  }
  return true;
}

// A heat map drawn `with image` must be a uniform grid of at least 2 × 2; otherwise each
// cell is drawn as its own box.
bool IsUniform(const std::vector<double>& v) {
  if (v.size() < 2) return false;
  const double step = (v.back() - v.front()) / static_cast<double>(v.size() - 1);
  for (std::size_t i = 1; i < v.size(); ++i) {
    if (std::abs((v[i] - v[i - 1]) - step) > 1e-6 * std::abs(step)) return false;
  }
  return true;
}

// Half the distance to the neighbours on each side (cell edges for the box drawing).
std::pair<double, double> CellEdges(const std::vector<double>& v, std::size_t i) {
  const double lower = i > 0 ? 0.5 * (v[i] - v[i - 1]) : (v.size() > 1 ? 0.5 * (v[1] - v[0]) : 0.5);
  const double upper = i + 1 < v.size() ? 0.5 * (v[i + 1] - v[i]) : (v.size() > 1 ? lower : 0.5);
  return {v[i] - lower, v[i] + upper};
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Tail(const std::string& text, std::size_t max_bytes) {
  std::string t = text;
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ' || t.back() == '\r')) t.pop_back();
  if (t.size() <= max_bytes) return t;
  return "..." + t.substr(t.size() - max_bytes);
}

bool WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.flush();
  return out.good();
}

// The private working directory of one RenderSvg call, removed with everything in it.
class TemporaryDirectory {
 public:
  explicit TemporaryDirectory(const std::string& work_directory) {
    std::error_code ec;
    fs::path base = work_directory.empty() ? fs::temp_directory_path(ec) : fs::path(work_directory);
    if (ec) base = "/tmp";
    std::string pattern = (base / "primer-plot-XXXXXX").string();
    if (::mkdtemp(pattern.data()) != nullptr) {
      path_ = pattern;
    } else {
      error_ = std::strerror(errno);
    }
  }
  ~TemporaryDirectory() {
    if (!path_.empty()) {
      std::error_code ec;
      fs::remove_all(path_, ec);
    }
  }
  TemporaryDirectory(const TemporaryDirectory&) = delete;
  TemporaryDirectory& operator=(const TemporaryDirectory&) = delete;
  const fs::path& path() const { return path_; }
  const std::string& error() const { return error_; }

 private:
  fs::path path_;
  std::string error_;
};

bool HasFinitePoint(const Plot& plot) {
  for (const Series& s : plot.series) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) return true;
    }
  }
  if (plot.heat_map) {
    const MatrixX& v = plot.heat_map->values;
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      if (std::isfinite(v.data()[i])) return true;
    }
  }
  return false;
}

// gnuplot silently drops the whole key below the plot when one entry is wider than the
// canvas; it fits about (width - 60) / 8 characters of Arial 12. Longer names are shortened
// (at a UTF-8 character boundary) so that the key stays; the data table has the full name.
std::string KeyText(const std::string& name, int width_px) {
  const std::size_t limit = static_cast<std::size_t>(std::max(8, (width_px - 80) / 8));
  if (name.size() <= limit) return name;
  std::size_t cut = limit - 3;
  while (cut > 0 && (static_cast<unsigned char>(name[cut]) & 0xC0) == 0x80) --cut;
  return name.substr(0, cut) + "...";
}

std::string StyleClause(const Series& s) {
  std::string clause = " with " + std::string(ToString(s.style));
  if (s.style != SeriesStyle::kPoints) clause += " lw " + Number(s.line_width);
  if (s.style != SeriesStyle::kLines) clause += " pt 7 ps 0.5";
  return clause;
}

// Writes the data files and returns the gnuplot script, or an empty string with *error set.
std::string WriteScript(const Plot& plot, const fs::path& dir, const fs::path& svg_path,
                        std::string* error) {
  std::ostringstream script;
  script << "set encoding utf8\n"
         << "set terminal svg size " << plot.width_px << "," << plot.height_px
         << " noenhanced font 'Arial,12' background rgb 'white'\n"
         << "set output " << GnuplotQuote(svg_path.string()) << "\n";
  if (!plot.title.empty()) script << "set title " << GnuplotQuote(plot.title) << "\n";
  if (!plot.x_label.empty()) script << "set xlabel " << GnuplotQuote(plot.x_label) << "\n";
  if (!plot.y_label.empty()) script << "set ylabel " << GnuplotQuote(plot.y_label) << "\n";
  script << "set grid\nset key below\n";
  if (plot.equal_axes) script << "set size ratio -1\n";
  if (plot.x_range) {
    script << "set xrange [" << Number(plot.x_range->first) << ":" << Number(plot.x_range->second)
           << "]\n";
  }
  if (plot.y_range) {
    script << "set yrange [" << Number(plot.y_range->first) << ":" << Number(plot.y_range->second)
           << "]\n";
  }

  std::vector<std::string> clauses;
  if (plot.heat_map) {
    const HeatMap& h = *plot.heat_map;
    const bool image = IsUniform(h.x) && IsUniform(h.y);
    std::ostringstream data;
    for (std::size_t i = 0; i < h.y.size(); ++i) {
      const auto [y0, y1] = CellEdges(h.y, i);
      for (std::size_t j = 0; j < h.x.size(); ++j) {
        const double z = h.values(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
        if (image) {
          data << Number(h.x[j]) << " " << Number(h.y[i]) << " " << Number(z) << "\n";
        } else {
          const auto [x0, x1] = CellEdges(h.x, j);
          data << Number(h.x[j]) << " " << Number(h.y[i]) << " " << Number(x0) << " " << Number(x1)
               << " " << Number(y0) << " " << Number(y1) << " " << Number(z) << "\n";
        }
      }
      data << "\n";
    }
    const fs::path file = dir / "heat_map.dat";
    if (!WriteText(file, data.str())) {
      *error = "cannot write " + file.string();
      return {};
    }
    if (!h.value_label.empty()) script << "set cblabel " << GnuplotQuote(h.value_label) << "\n";
    // A perceptually ordered map (viridis-like), readable in grey too.
    script << "set palette defined (0 '#440154', 1 '#3b528b', 2 '#21918c', 3 '#5ec962', "
              "4 '#fde725')\n";
    if (!plot.x_range) {
      script << "set xrange [" << Number(CellEdges(h.x, 0).first) << ":"
             << Number(CellEdges(h.x, h.x.size() - 1).second) << "]\n";
    }
    if (!plot.y_range) {
      script << "set yrange [" << Number(CellEdges(h.y, 0).first) << ":"
             << Number(CellEdges(h.y, h.y.size() - 1).second) << "]\n";
    }
    if (!h.y_tick_labels.empty()) {
      script << "set ytics (";
      for (std::size_t i = 0; i < h.y.size(); ++i) {
        script << (i > 0 ? ", " : "") << GnuplotQuote(h.y_tick_labels[i]) << " " << Number(h.y[i]);
      }
      script << ")\n";
    }
    if (image) {
      clauses.push_back(GnuplotQuote(file.string()) + " using 1:2:3 with image notitle");
    } else {
      clauses.push_back(GnuplotQuote(file.string()) +
                        " using 1:2:3:4:5:6:7 with boxxyerror fs solid 1.0 noborder "
                        "fc palette notitle");
    }
  }
  for (std::size_t k = 0; k < plot.series.size(); ++k) {
    const Series& s = plot.series[k];
    std::ostringstream data;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      data << Number(s.x[i]) << " " << Number(s.y[i]) << "\n";
    }
    const fs::path file = dir / ("series_" + std::to_string(k) + ".dat");
    if (!WriteText(file, data.str())) {
      *error = "cannot write " + file.string();
      return {};
    }
    std::string clause = GnuplotQuote(file.string()) + " using 1:2" + StyleClause(s);
    clause +=
        s.name.empty() ? " notitle" : " title " + GnuplotQuote(KeyText(s.name, plot.width_px));
    clauses.push_back(clause);
  }
  if (std::none_of(plot.series.begin(), plot.series.end(),
                   [](const Series& s) { return !s.name.empty(); })) {
    script << "unset key\n";
  }
  script << "plot ";
  for (std::size_t c = 0; c < clauses.size(); ++c) {
    script << (c > 0 ? ", \\\n     " : "") << clauses[c];
  }
  script << "\nunset output\n";
  return script.str();
}

double Seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

// posix_spawn's attribute and file-action objects, destroyed on every path.
struct SpawnSetup {
  posix_spawn_file_actions_t actions;
  posix_spawnattr_t attributes;
  SpawnSetup() {
    posix_spawn_file_actions_init(&actions);
    posix_spawnattr_init(&attributes);
  }
  ~SpawnSetup() {
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attributes);
  }
  SpawnSetup(const SpawnSetup&) = delete;
  SpawnSetup& operator=(const SpawnSetup&) = delete;
};

}  // namespace

std::string_view ToString(SeriesStyle style) {
  switch (style) {
    case SeriesStyle::kLines:
      return "lines";
    case SeriesStyle::kPoints:
      return "points";
    case SeriesStyle::kLinesPoints:
      return "linespoints";
  }
  return "lines";
}

SeriesStyle SeriesStyleFromString(std::string_view text) {
  for (SeriesStyle s : {SeriesStyle::kLines, SeriesStyle::kPoints, SeriesStyle::kLinesPoints}) {
    if (text == ToString(s)) return s;
  }
  PRIMER_THROW("series style '", text, "' is not one of: lines, points, linespoints");
}

std::string_view ToString(PlotStatus status) {
  switch (status) {
    case PlotStatus::kNotRun:
      return "not_run";
    case PlotStatus::kDrawn:
      return "drawn";
    case PlotStatus::kNoData:
      return "no_data";
    case PlotStatus::kGnuplotMissing:
      return "gnuplot_missing";
    case PlotStatus::kGnuplotFailed:
      return "gnuplot_failed";
    case PlotStatus::kTimedOut:
      return "timed_out";
  }
  return "not_run";
}

bool Plot::IsValid(std::string* why) const {
  if (width_px < 100 || width_px > 4000) {
    return SetWhy(why,
                  internal::Concatenate("Plot: width_px = ", width_px, ", must be in [100, 4000]"));
  }
  if (height_px < 100 || height_px > 4000) {
    return SetWhy(
        why, internal::Concatenate("Plot: height_px = ", height_px, ", must be in [100, 4000]"));
  }
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    if (s.x.size() != s.y.size()) {
      return SetWhy(
          why, internal::Concatenate("Plot: series[", k, "] '", s.name, "': x has ", s.x.size(),
                                     " values, y has ", s.y.size(), "; must match"));
    }
    if (!(std::isfinite(s.line_width) && s.line_width > 0)) {
      return SetWhy(why, internal::Concatenate("Plot: series[", k, "] '", s.name,
                                               "': line_width = ", s.line_width, ", must be > 0"));
    }
    if (s.style != SeriesStyle::kLines && s.style != SeriesStyle::kPoints &&
        s.style != SeriesStyle::kLinesPoints) {
      return SetWhy(why, internal::Concatenate("Plot: series[", k, "] '", s.name, "': style = ",
                                               static_cast<int>(s.style), " is not a SeriesStyle"));
    }
  }
  if (heat_map) {
    const HeatMap& h = *heat_map;
    if (h.x.empty() || h.y.empty()) {
      return SetWhy(why, internal::Concatenate("Plot: heat_map has ", h.x.size(), " x and ",
                                               h.y.size(), " y cells, needs >= 1 of each"));
    }
    if (!AllFiniteIncreasing(h.x) || !AllFiniteIncreasing(h.y)) {
      return SetWhy(why, "Plot: heat_map x and y must be finite and strictly increasing");
    }
    if (h.values.rows() != static_cast<Eigen::Index>(h.y.size()) ||
        h.values.cols() != static_cast<Eigen::Index>(h.x.size())) {
      return SetWhy(why, internal::Concatenate("Plot: heat_map values is ", h.values.rows(), " × ",
                                               h.values.cols(), ", must be ny × nx = ", h.y.size(),
                                               " × ", h.x.size()));
    }
    if (!h.y_tick_labels.empty() && h.y_tick_labels.size() != h.y.size()) {
      return SetWhy(
          why, internal::Concatenate("Plot: heat_map y_tick_labels has ", h.y_tick_labels.size(),
                                     " names, must be empty or ny = ", h.y.size()));
    }
  }
  return RangeValid(x_range, "x_range", why) && RangeValid(y_range, "y_range", why);
}

bool PlotOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!CheckFields(*this, &problem)) return SetWhy(why, "PlotOptions: " + problem);
  if (gnuplot.empty()) return SetWhy(why, "PlotOptions: field 'gnuplot': is empty, must name a program");
  return true;
}

std::string RenderedPlot::BriefReport() const {
  if (status == PlotStatus::kDrawn) {
    return internal::Concatenate("drawn in ", wall_time_s, " s");
  }
  return std::string(ToString(status)) + (reason.empty() ? "" : ": " + reason);
}

std::string GnuplotQuote(std::string_view text) {
  std::string quoted = "'";
  for (char c : text) {
    if (c == '\'') {
      quoted += "''";
    } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      quoted += ' ';
    } else {
      quoted += c;
    }
  }
  quoted += "'";
  return quoted;
}

std::optional<std::string> FindProgram(const std::string& name) {
  const auto executable = [](const std::string& path) {
    struct stat info;
    return ::stat(path.c_str(), &info) == 0 && S_ISREG(info.st_mode) &&
           ::access(path.c_str(), X_OK) == 0;
  };
  if (name.empty()) return std::nullopt;
  if (name.find('/') != std::string::npos) {
    if (executable(name)) return name;
    return std::nullopt;
  }
  const char* path_env = std::getenv("PATH");
  // POSIX: an unset PATH means the system default; an empty entry means the current directory.
  const std::string path = path_env != nullptr ? path_env : "/usr/local/bin:/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= path.size()) {
    std::size_t end = path.find(':', start);
    if (end == std::string::npos) end = path.size();
    const std::string candidate =
        (end > start ? path.substr(start, end - start) : std::string(".")) + "/" + name;
    if (executable(candidate)) return candidate;
    start = end + 1;
  }
  return std::nullopt;
}

RenderedPlot RenderSvg(const Plot& plot, const PlotOptions& options) {
  std::string why;
  PRIMER_THROW_UNLESS(plot.IsValid(&why), "RenderSvg: ", why);
  PRIMER_THROW_UNLESS(options.IsValid(&why), "RenderSvg: ", why);
  const auto start = std::chrono::steady_clock::now();
  RenderedPlot result;
  const auto finish = [&](PlotStatus status, std::string reason) {
    result.status = status;
    result.reason = std::move(reason);
    result.wall_time_s = Seconds(std::chrono::steady_clock::now() - start);
    if (status != PlotStatus::kDrawn) result.svg.clear();
    return result;
  };

  if (!HasFinitePoint(plot)) {
    return finish(PlotStatus::kNoData, "no finite data point to draw");
  }
  const std::optional<std::string> program = FindProgram(options.gnuplot);
  if (!program) {
    if (options.gnuplot.find('/') != std::string::npos) {
      return finish(PlotStatus::kGnuplotMissing, "gnuplot program '" + options.gnuplot +
                                                     "' does not exist or is not executable");
    }
    const char* path_env = std::getenv("PATH");
    return finish(PlotStatus::kGnuplotMissing,
                  "'" + options.gnuplot + "' not found on PATH (" +
                      (path_env != nullptr ? path_env : "unset") +
                      "); install gnuplot (Debian: gnuplot-nox) to draw plots");
  }
  result.gnuplot_used = *program;

  TemporaryDirectory dir(options.work_directory);
  if (dir.path().empty()) {
    return finish(PlotStatus::kGnuplotFailed,
                  "cannot create a temporary directory for gnuplot: " + dir.error());
  }
  const fs::path svg_path = dir.path() / "plot.svg";
  const fs::path script_path = dir.path() / "plot.gp";
  const fs::path stdout_path = dir.path() / "stdout.txt";
  const fs::path stderr_path = dir.path() / "stderr.txt";
  std::string error;
  const std::string script = WriteScript(plot, dir.path(), svg_path, &error);
  if (script.empty() || !WriteText(script_path, script)) {
    return finish(PlotStatus::kGnuplotFailed, "cannot write gnuplot's input files: " +
                                                  (error.empty() ? script_path.string() : error));
  }

  // Run gnuplot directly (no shell), in its own process group so that a timeout kills it and
  // anything it started; stdin from /dev/null so that it can never wait for input.
  SpawnSetup setup;
  posix_spawn_file_actions_addopen(&setup.actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  const std::string out_file = stdout_path.string(), err_file = stderr_path.string();
  posix_spawn_file_actions_addopen(&setup.actions, STDOUT_FILENO, out_file.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_addopen(&setup.actions, STDERR_FILENO, err_file.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0600);
  const std::string work_dir = dir.path().string();
  posix_spawn_file_actions_addchdir_np(&setup.actions, work_dir.c_str());
  sigset_t no_signals;
  sigemptyset(&no_signals);
  sigset_t default_signals;
  sigemptyset(&default_signals);
  sigaddset(&default_signals, SIGPIPE);
  posix_spawnattr_setsigmask(&setup.attributes, &no_signals);
  posix_spawnattr_setsigdefault(&setup.attributes, &default_signals);
  posix_spawnattr_setpgroup(&setup.attributes, 0);
  posix_spawnattr_setflags(&setup.attributes,
                           POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  std::string arg0 = *program, arg1 = "-d", arg2 = script_path.string();
  char* argv[] = {arg0.data(), arg1.data(), arg2.data(), nullptr};
  pid_t pid = -1;
  const int spawn_error =
      posix_spawn(&pid, program->c_str(), &setup.actions, &setup.attributes, argv, environ);
  if (spawn_error != 0) {
    return finish(PlotStatus::kGnuplotFailed,
                  "cannot start '" + *program + "': " + std::strerror(spawn_error));
  }

  const auto deadline = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(options.timeout_s));
  int wait_status = 0;
  bool timed_out = false;
  auto pause = std::chrono::milliseconds(1);
  for (;;) {
    const pid_t done = ::waitpid(pid, &wait_status, WNOHANG);
    if (done == pid) break;
    if (done < 0 && errno != EINTR) {
      const int wait_error = errno;
      ::kill(-pid, SIGKILL);
      return finish(PlotStatus::kGnuplotFailed,
                    std::string("cannot wait for gnuplot: ") + std::strerror(wait_error));
    }
    if (std::chrono::steady_clock::now() >= deadline) {
      timed_out = true;
      ::kill(-pid, SIGKILL);
      while (::waitpid(pid, &wait_status, 0) < 0 && errno == EINTR) {
      }
      break;
    }
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::milliseconds(20));
  }

  result.gnuplot_messages = Tail(ReadFile(stdout_path) + ReadFile(stderr_path), kMaxMessageBytes);
  const std::string said =
      result.gnuplot_messages.empty()
          ? std::string()
          : "; gnuplot said: " + Tail(result.gnuplot_messages, kMaxReasonMessageBytes);
  if (timed_out) {
    return finish(PlotStatus::kTimedOut,
                  internal::Concatenate("gnuplot did not finish within ", options.timeout_s,
                                        " s and was stopped", said));
  }
  if (WIFSIGNALED(wait_status)) {
    return finish(PlotStatus::kGnuplotFailed,
                  internal::Concatenate("gnuplot was killed by signal ", WTERMSIG(wait_status),
                                        " (", strsignal(WTERMSIG(wait_status)), ")", said));
  }
  if (!WIFEXITED(wait_status) || WEXITSTATUS(wait_status) != 0) {
    return finish(
        PlotStatus::kGnuplotFailed,
        internal::Concatenate("gnuplot exited with status ",
                              WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : -1, said));
  }
  result.svg = ReadFile(svg_path);
  const auto open = result.svg.find("<svg");
  if (open == std::string::npos || result.svg.find("</svg>", open) == std::string::npos) {
    return finish(PlotStatus::kGnuplotFailed, "gnuplot exited normally but wrote no SVG" + said);
  }
  return finish(PlotStatus::kDrawn, "");
}

}  // namespace primer::report
