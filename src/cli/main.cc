// The `primer` command: see cli/commands.h and DESIGN.md ("The command line").
#include <iostream>
#include <string>
#include <vector>

#include "cli/commands.h"

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  return primer::cli::Run(args, std::cout, std::cerr);
}
