// boards/common's command-line kit: the exit codes every program shares,
// CLI11's parse errors mapped onto them, and strict HOST:PORT parsing.
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "sidestep/boards/cli.hpp"

namespace {

using namespace sidestep;

TEST(CliHostPort, AcceptsHostAndHostPortOnly) {
  std::string err;
  auto hp = cli::parse_host_port("192.168.1.10:30200", 1, err);
  ASSERT_TRUE(hp);
  EXPECT_EQ(hp->host, "192.168.1.10");
  EXPECT_EQ(hp->port, 30200);
  hp = cli::parse_host_port("scanner.local", 2112, err);
  ASSERT_TRUE(hp);
  EXPECT_EQ(hp->host, "scanner.local");
  EXPECT_EQ(hp->port, 2112);
  hp = cli::parse_host_port("h:65535", 1, err);
  ASSERT_TRUE(hp);
  EXPECT_EQ(hp->port, 65535);
  hp = cli::parse_host_port("h:1", 7, err);
  ASSERT_TRUE(hp);
  EXPECT_EQ(hp->port, 1);
}

TEST(CliHostPort, RefusesEverythingElseByName) {
  for (const char* bad : {"h:30200x", "h:0", "h:65536", "h:", ":30200", "", "h:-1", "h:+5", "h: 5", "h:5 ", "h:0x10",
                          "h:99999999999999999999", "h:1:2"}) {
    std::string err;
    EXPECT_FALSE(cli::parse_host_port(bad, 1, err)) << bad;
    EXPECT_FALSE(err.empty()) << bad;
  }
}

int run(std::vector<std::string> args, bool with_required = true) {
  CLI::App app{"test"};
  int n = 0;
  std::string target;
  app.add_option("--n", n)->check(CLI::Range(0, 10));
  if (with_required) app.add_option("target", target)->required();
  std::vector<char*> argv;
  std::string name = "prog";
  argv.push_back(name.data());
  for (auto& a : args) argv.push_back(a.data());
  const auto rc = cli::parse(app, static_cast<int>(argv.size()), argv.data());
  return rc ? *rc : -1;  // -1: go on
}

TEST(CliParse, ParseErrorsAreUsageAndHelpIsOk) {
  EXPECT_EQ(run({"x"}), -1);
  EXPECT_EQ(run({"x", "--n", "3"}), -1);
  EXPECT_EQ(run({}), cli::code(cli::Exit::usage));                   // a required argument missing
  EXPECT_EQ(run({"x", "--n", "11"}), cli::code(cli::Exit::usage));   // out of its range
  EXPECT_EQ(run({"x", "--n", "abc"}), cli::code(cli::Exit::usage));  // not a number
  EXPECT_EQ(run({"x", "--bogus"}), cli::code(cli::Exit::usage));     // unknown option
  EXPECT_EQ(run({"x", "y", "z"}), cli::code(cli::Exit::usage));      // too many arguments
  EXPECT_EQ(run({"--help"}), cli::code(cli::Exit::ok));
  EXPECT_EQ(cli::code(cli::Exit::usage), 1);
  EXPECT_EQ(cli::code(cli::Exit::cannot_connect), 2);
  EXPECT_EQ(cli::code(cli::Exit::refused), 3);
  EXPECT_EQ(cli::code(cli::Exit::lost), 4);
  EXPECT_EQ(cli::code(cli::Exit::failed), 5);
  EXPECT_NE(std::string(cli::exit_codes_help()).find("1 usage"), std::string::npos);
}

}  // namespace
