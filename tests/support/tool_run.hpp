// Test support: runs a command-line tool as a process (through the shell,
// so a cross build's emulator prefix works) and collects its exit status,
// its stdout lines and its stderr.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace sidestep::test {

struct ToolRun {
  int status = -1;  ///< the exit status, or -1 when it did not exit normally
  std::vector<std::string> lines;
  std::string err;
};

inline ToolRun run_tool(const std::string& tool, const std::string& args) {
  const std::string errfile = ::testing::TempDir() + "tool-" + std::to_string(::getpid()) + ".err";
  const std::string cmd = tool + " " + args + " 2>" + errfile;
  ToolRun r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::string out;
  char buf[65536];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::istringstream is(out);
  for (std::string line; std::getline(is, line);) r.lines.push_back(line);
  std::ifstream e(errfile);
  r.err.assign(std::istreambuf_iterator<char>(e), std::istreambuf_iterator<char>());
  ::unlink(errfile.c_str());
  return r;
}

}  // namespace sidestep::test
