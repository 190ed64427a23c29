// The runner of the hostile-input tables (hostile.h): one process per row,
// time-bounded, in a fresh working folder, with the checks every row shares.
#include "hostile.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace scanimate::hostile {
namespace {

// What no bad input may ever print: a crash, a C++ runtime message, OpenCV's
// own warning before the real error.
const char* const kNeverPrinted[] = {"terminate called", "std::bad_alloc", "[ WARN",
                                     "Segmentation fault", "Aborted"};
// An error is one short line (a few, at most), never a dump of every problem.
constexpr std::size_t kMaxErrorOutput = 4096;

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos;
       at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  return text;
}

std::string Expand(const std::string& text, const Places& places) {
  return Replace(Replace(text, "{in}", places.inputs.string()), "{case}", places.work.string());
}

struct RunResult {
  bool timed_out = false;
  int signal = 0;      // the signal that ended it, 0 if it exited
  int exit_code = -1;  // when it exited
  std::string output;  // stdout and stderr together (the first MB)
  std::uintmax_t output_bytes = 0;
};

// Runs `scanimate args` in `work` with its output in `output_file`; kills its
// whole process group after `timeout_s`.
// `interrupt`, when given, is asked every poll whether to send `signal` now
// (once).
RunResult RunScanimate(const std::vector<std::string>& args, const fs::path& work,
                       const fs::path& output_file, int timeout_s,
                       const std::function<bool()>& interrupt = {}, int signal = 0) {
  std::vector<std::string> argv_text = {SCANIMATE_EXE};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& arg : argv_text) argv.push_back(arg.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    setpgid(0, 0);
    const int out = open(output_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int in = open("/dev/null", O_RDONLY);
    if (out < 0 || in < 0 || chdir(work.c_str()) != 0) _exit(126);
    dup2(in, 0);
    dup2(out, 1);
    dup2(out, 2);
    execv(argv[0], argv.data());
    _exit(127);
  }
  setpgid(pid, pid);  // also here, so the group exists before any kill
  RunResult run;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
  int status = 0;
  bool interrupted = false;
  while (true) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (interrupt && !interrupted && interrupt()) {
      kill(pid, signal);
      interrupted = true;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      run.timed_out = true;
      kill(-pid, SIGKILL);
      waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (!run.timed_out) kill(-pid, SIGKILL);  // anything it left running
  if (WIFSIGNALED(status)) run.signal = WTERMSIG(status);
  if (WIFEXITED(status)) run.exit_code = WEXITSTATUS(status);
  std::error_code error;
  run.output_bytes = fs::file_size(output_file, error);
  std::ifstream in(output_file, std::ios::binary);
  run.output.resize(1 << 20);
  in.read(run.output.data(), static_cast<std::streamsize>(run.output.size()));
  run.output.resize(static_cast<std::size_t>(in.gcount()));
  return run;
}

// Every path under `folder`, relative to it.
std::set<std::string> Listing(const fs::path& folder) {
  std::set<std::string> paths;
  std::error_code error;
  for (auto it = fs::recursive_directory_iterator(folder, error);
       !error && it != fs::recursive_directory_iterator(); it.increment(error)) {
    paths.insert(fs::relative(it->path(), folder).string());
  }
  return paths;
}

bool IsStaging(const std::string& path) {
  return path.find(".scanimate-partial-") != std::string::npos;
}

bool Under(const std::string& path, const std::string& prefix) {
  return path == prefix || path.rfind(prefix + "/", 0) == 0;
}

void MakeInputs(const fs::path& folder) {
  fs::create_directories(folder);
  const auto must = [&](const std::vector<std::string>& args) {
    const RunResult run = RunScanimate(args, folder, folder.parent_path() / "inputs.log", 300);
    if (run.exit_code != 0) {
      throw std::runtime_error("making the hostile suite's inputs failed: " + run.output);
    }
  };
  must({"example", "--out", "example", "--frames", "2", "--target-triangles", "2000"});
  must({"sim", "--out", "session", "--cameras", "2", "--width", "32", "--height", "24", "--frames",
        "2", "--duration", "1", "--triangles", "20000", "--quiet"});
  fs::copy_file(folder / "session/background/cam0.png", folder / "plate.png");
}

}  // namespace

std::string Text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void Write(const fs::path& file, const std::string& content) {
  if (file.has_parent_path()) fs::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary);
  out << content;
  if (!out) throw std::runtime_error("cannot write " + file.string());
}

std::vector<std::string> With(std::vector<std::string> args,
                              const std::vector<std::pair<std::string, std::string>>& with) {
  for (const auto& [key, value] : with) {
    bool replaced = false;
    for (std::size_t i = 0; i + 1 < args.size(); ++i) {
      if (args[i] == key) {
        args[i + 1] = value;
        replaced = true;
        break;
      }
    }
    if (!replaced) {
      args.push_back(key);
      args.push_back(value);
    }
  }
  return args;
}

fs::path Inputs() {
  static const fs::path folder = [] {
    const fs::path inputs = fs::path(SCANIMATE_BINARY_DIR) / "hostile-inputs";
    // Rebuilt when the program changes: the stamp is its modification time.
    struct stat exe {};
    stat(SCANIMATE_EXE, &exe);
    const std::string stamp =
        std::to_string(exe.st_mtim.tv_sec) + "." + std::to_string(exe.st_mtim.tv_nsec);
    const int lock = open((inputs.string() + ".lock").c_str(), O_RDWR | O_CREAT, 0644);
    if (lock < 0 || flock(lock, LOCK_EX) != 0) throw std::runtime_error("cannot lock the inputs");
    std::error_code error;
    std::ifstream stamp_file(inputs / "stamp");
    std::string found;
    std::getline(stamp_file, found);
    if (found != stamp) {
      fs::remove_all(inputs, error);
      const fs::path staging = inputs.string() + ".new";
      fs::remove_all(staging, error);
      MakeInputs(staging);
      Write(staging / "stamp", stamp + "\n");
      fs::rename(staging, inputs);
    }
    flock(lock, LOCK_UN);
    close(lock);
    return inputs;
  }();
  return folder;
}

std::string CaseName(const ::testing::TestParamInfo<Case>& info) { return info.param.name; }

TEST_P(HostileTest, Run) {
  const Case& c = GetParam();
  const fs::path root = fs::temp_directory_path() /
                        ("scanimate_hostile_" + std::to_string(::getpid()) + "_" + c.name);
  fs::remove_all(root);
  const Places places{Inputs(), root / "work"};
  fs::create_directories(places.work);
  for (const File& file : c.files) {
    const fs::path path = places.work / file.path;
    if (!file.path.empty() && file.path.back() == '/') {
      fs::create_directories(path);
    } else {
      Write(path, Expand(file.content, places));
    }
  }
  if (c.prepare) c.prepare(places);
  std::vector<std::string> args;
  for (const std::string& arg : c.args) args.push_back(Expand(arg, places));
  const std::set<std::string> before = Listing(places.work);

  std::function<bool()> interrupt;
  bool interrupted = false;
  if (c.signal != 0) {
    interrupt = [&] {
      std::error_code error;
      for (auto it = fs::directory_iterator(places.work / c.signal_in, error);
           !error && it != fs::directory_iterator(); it.increment(error)) {
        if (it->path().filename().string().rfind(c.signal_when, 0) == 0) interrupted = true;
      }
      return interrupted;
    };
  }
  const RunResult run =
      RunScanimate(args, places.work, root / "output.txt", c.timeout_s, interrupt, c.signal);

  std::string command = "scanimate";
  for (const std::string& arg : args) command += " " + (arg.size() > 200 ? "<long>" : arg);
  SCOPED_TRACE(command + "\n--- output ---\n" + run.output.substr(0, 2000));
  EXPECT_FALSE(run.timed_out) << "hang: killed after " << c.timeout_s << " s";
  if (!run.timed_out && !(c.signal != 0 && run.signal == c.signal)) {
    EXPECT_EQ(run.signal, 0) << "crashed: signal " << run.signal << " (" << strsignal(run.signal)
                             << ")";
  }
  if (c.signal != 0) {
    EXPECT_TRUE(interrupted) << "the run ended before " << c.signal_when << "* appeared";
  } else if (!run.timed_out && run.signal == 0) {
    EXPECT_EQ(run.exit_code, c.exit_code);
  }
  // (The output itself is in the trace above.)
  const auto holds = [&](const std::string& piece) {
    return run.output.find(piece) != std::string::npos;
  };
  for (const std::string& piece : c.message) {
    EXPECT_TRUE(holds(Expand(piece, places))) << "the message lacks \"" << piece << "\"";
  }
  for (const std::string& piece : c.forbidden)
    EXPECT_FALSE(holds(piece)) << "the message holds \"" << piece << "\"";
  for (const char* piece : kNeverPrinted)
    EXPECT_FALSE(holds(piece)) << "the output holds \"" << piece << "\"";
  if (c.exit_code != 0 && c.signal == 0) {
    EXPECT_LE(run.output_bytes, kMaxErrorOutput)
        << "an error of " << run.output_bytes << " bytes: list a few, then \"and N more\"";
  }

  // Nothing left behind: only what a success may create, no staging anywhere.
  const std::set<std::string> after = Listing(places.work);
  for (const std::string& path : after) {
    EXPECT_FALSE(IsStaging(path)) << "staging left: " << path;
    if (before.count(path) != 0) continue;
    bool allowed = false;
    for (const std::string& prefix : c.may_create) allowed = allowed || Under(path, prefix);
    EXPECT_TRUE(allowed) << "left behind: " << path;
  }
  for (const std::string& path : c.must_vanish) {
    EXPECT_FALSE(fs::exists(places.work / path)) << "not removed: " << path;
  }
  for (const std::string& path : Listing(places.inputs))
    EXPECT_FALSE(IsStaging(path)) << "staging left in the shared inputs: " << path;
  if (c.verify) c.verify(places);
  fs::remove_all(root);
}

}  // namespace scanimate::hostile
