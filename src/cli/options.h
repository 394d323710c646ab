#pragma once

/// @file
/// What every `primer` command parses its options with, so that they all read a command line
/// the same way.

#include <boost/program_options.hpp>
#include <string>
#include <vector>

namespace primer::cli {

/// Boost's unix style without option guessing: `--samp` is an unknown option, not
/// `--samples` (README: unknown options are errors). Every command uses it.
inline constexpr int kOptionStyle = boost::program_options::command_line_style::unix_style &
                                    ~boost::program_options::command_line_style::allow_guessing;

/// Parses `args` against `options` with kOptionStyle and the given positional description.
inline boost::program_options::parsed_options ParseCommandLine(
    const std::vector<std::string>& args,
    const boost::program_options::options_description& options,
    const boost::program_options::positional_options_description& positional = {}) {
  return boost::program_options::command_line_parser(args)
      .options(options)
      .style(kOptionStyle)
      .positional(positional)
      .run();
}

}  // namespace primer::cli
