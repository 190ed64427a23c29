#pragma once
// The hostile-input suites (issue 15): each case runs the real `scanimate`
// program as a process on bad input and checks what a user sees: the exit
// code, a piece of the one-line message, that nothing was left behind (no
// output, no folder, no `.scanimate-partial-*` staging) and that it neither
// crashed nor hung (every run is killed after its time bound).
//
// A case is one row of a table; each suite (one per command and config) is a
// table instantiated as a parameterised test, so ctest names every row
// (`Retarget/HostileTest.Run/ThreadsHuge`).
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace scanimate::hostile {

namespace fs = std::filesystem;

// A file the case writes into its (fresh, empty) working folder first. A
// path ending in '/' is a folder.
struct File {
  std::string path;
  std::string content;
};

// Where a case's placeholders point. In arguments and file contents "{in}"
// becomes the shared valid inputs (Inputs() below) and "{case}" the case's
// working folder, which is also the program's working directory.
struct Places {
  fs::path inputs;
  fs::path work;
};

struct Case {
  std::string name;               // the gtest name of the row
  std::vector<std::string> args;  // after `scanimate`
  std::vector<File> files;        // written before the run
  // More preparation than plain files (copying and damaging a valid input).
  std::function<void(const Places&)> prepare;
  int exit_code = 2;                     // 2: bad input; 0: success
  std::vector<std::string> message;      // substrings the output must hold
  std::vector<std::string> forbidden;    // substrings it must not hold
  std::vector<std::string> may_create;   // paths (relative to the work folder) a success may add
  std::vector<std::string> must_vanish;  // paths the run must remove (stale staging)
  // More checks of what the run left (a partial result's contents), after
  // the others; gtest EXPECTs.
  std::function<void(const Places&)> verify;
  int timeout_s = 30;  // past it the run is a hang: killed, failed
  // An interrupted run: `signal` is sent once an entry whose name starts
  // with `signal_when` appears in the folder `signal_in`. The run may then
  // end by that signal or with any exit code; what it leaves is checked.
  int signal = 0;
  std::string signal_in;
  std::string signal_when;
};

// The valid inputs every case damages one piece of, written once per build
// tree (under a lock, so parallel ctest cases share them):
//   example/  `scanimate example --frames 2 --target-triangles 2000`
//   session/  a 2-camera 32x24, 2-frame `scanimate sim` session (cam0, cam1)
//   plate.png the 32x24 background plate of session's cam0
fs::path Inputs();

// Helpers for the tables.
std::string Text(const fs::path& file);  // a file's bytes
void Write(const fs::path& file, const std::string& content);
// args with each "--key value" pair replaced by the one in `with` (or
// appended), so a row changes one option of a valid command line.
std::vector<std::string> With(std::vector<std::string> args,
                              const std::vector<std::pair<std::string, std::string>>& with);

// gtest prints a row by its name.
inline void PrintTo(const Case& c, std::ostream* out) { *out << c.name; }

// A row: the rest of Case at its defaults.
inline Case MakeCase(std::string name, std::vector<std::string> args, std::vector<File> files,
                     std::vector<std::string> message) {
  Case c;
  c.name = std::move(name);
  c.args = std::move(args);
  c.files = std::move(files);
  c.message = std::move(message);
  return c;
}

class HostileTest : public ::testing::TestWithParam<Case> {};

// The gtest name of a row.
std::string CaseName(const ::testing::TestParamInfo<Case>& info);

}  // namespace scanimate::hostile
