#pragma once

/// @file
/// What every `primer` command parses its options with, so that they all read a command line
/// the same way.

#include <boost/program_options.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "common/error.h"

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

/// Parses a command that takes options only: `args` against `options` (kOptionStyle) into a
/// variables map; a positional argument is refused by name.
/// @throws primer::Error "unexpected argument 'X': primer <command> takes options only", or
///   Boost's error for an unknown or malformed option.
inline boost::program_options::variables_map ParseOptionsOnly(
    const std::vector<std::string>& args,
    const boost::program_options::options_description& options, std::string_view command) {
  namespace po = boost::program_options;
  // Positional arguments are collected (into the map, not a variable: notify() runs later,
  // in the caller) only to be rejected by name.
  po::options_description hidden;
  hidden.add_options()("positional", po::value<std::vector<std::string>>());
  po::options_description all;
  all.add(options).add(hidden);
  po::positional_options_description positions;
  positions.add("positional", -1);
  po::variables_map vm;
  po::store(ParseCommandLine(args, all, positions), vm);
  if (vm.count("positional") != 0) {
    PRIMER_THROW("unexpected argument '",
                 vm["positional"].as<std::vector<std::string>>().front(), "': primer ", command,
                 " takes options only");
  }
  return vm;
}

}  // namespace primer::cli
