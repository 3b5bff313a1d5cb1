// bench_memory: the peak memory of `trailsim capture` and `trailsim check`
// against the number of rays. Each point runs the trailsim program in a
// child process and reads the child's peak resident set (ru_maxrss from
// wait4), so every point starts from a fresh process and the figure is what
// /usr/bin/time -f %M would print. Capture writes its trace to --tmp and the
// file is removed after each point. Not a test: it prints a table (each
// point's peak also over the first point's of the same command) and one JSON
// line per point (prefix "json: ").
//
//   bench_memory [SCENE] [--points WxHxS,...] [--rays TYPE] [--camera ex,ey,ez,tx,ty,tz,ux,uy,uz,fov]
//                [--commands capture,check] [--threads N] [--tmp DIR] [--trailsim PATH]
//
// Defaults: ../shared/scenes/conference.glb seen from inside
// (0,300,0,1000,200,300,0,1,0,60), diffuse rays, points 1024x768 at 1, 4 and
// 8 spp (786k to 6.3M rays), capture and check --method hash, 2 threads, the
// trailsim beside this program. 2048x1536x8 adds 25M rays (a 2.6 GB trace in
// --tmp while it runs).
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#ifndef TRAILSIM_SHARED_SCENES
#define TRAILSIM_SHARED_SCENES "../shared/scenes"
#endif

namespace {

namespace fs = std::filesystem;

struct Point {
  uint32_t width = 0, height = 0, spp = 0;
};

struct Options {
  std::string scene = std::string(TRAILSIM_SHARED_SCENES) + "/conference.glb";
  std::vector<Point> points = {{1024, 768, 1}, {1024, 768, 4}, {1024, 768, 8}};
  std::string rays = "diffuse";
  std::string camera = "0,300,0,1000,200,300,0,1,0,60";
  std::vector<std::string> commands = {"capture", "check"};
  unsigned threads = 2;
  std::string tmp;
  std::string trailsim;
};

[[noreturn]] void usage(const std::string& why, int code) {
  if (code) std::fprintf(stderr, "bench_memory: error: %s\n", why.c_str());
  std::fprintf(code ? stderr : stdout,
               "usage: bench_memory [SCENE] [--points WxHxS,...] [--rays TYPE] [--camera ex,ey,ez,tx,ty,tz,ux,uy,uz,fov]\n"
               "                    [--commands capture,check] [--threads N] [--tmp DIR] [--trailsim PATH]\n"
               "  peak resident memory (ru_maxrss of a child process) of trailsim capture and\n"
               "  trailsim check --method hash at each image size and spp\n");
  std::exit(code);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, sep);) out.push_back(item);
  return out;
}

uint32_t parse_uint(const std::string& what, const std::string& v) {
  char* end = nullptr;
  errno = 0;
  const unsigned long n = std::strtoul(v.c_str(), &end, 10);
  if (v.empty() || *end || errno || n == 0 || n > (1ul << 20))
    usage(fmt::format("{} wants a whole number from 1, got '{}'", what, v), 2);
  return static_cast<uint32_t>(n);
}

Options parse(int argc, char** argv) {
  Options o;
  bool scene_given = false;
  auto value = [&](int& i) -> std::string {
    if (i + 1 >= argc) usage(fmt::format("{} needs a value", argv[i]), 2);
    return argv[++i];
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--points") {
      o.points.clear();
      for (const std::string& p : split(value(i), ',')) {
        const std::vector<std::string> f = split(p, 'x');
        if (f.size() != 3) usage(fmt::format("--points: '{}' is not WIDTHxHEIGHTxSPP", p), 2);
        o.points.push_back({parse_uint("--points width", f[0]), parse_uint("--points height", f[1]),
                            parse_uint("--points spp", f[2])});
      }
      if (o.points.empty()) usage("--points needs at least one point", 2);
    } else if (a == "--rays") {
      o.rays = value(i);
      if (o.rays != "primary" && o.rays != "shadow" && o.rays != "diffuse")
        usage(fmt::format("--rays: '{}' is not primary, shadow or diffuse", o.rays), 2);
    } else if (a == "--camera") {
      o.camera = value(i);
    } else if (a == "--commands") {
      o.commands = split(value(i), ',');
      for (const std::string& c : o.commands)
        if (c != "capture" && c != "check") usage(fmt::format("--commands: '{}' is not capture or check", c), 2);
      if (o.commands.empty()) usage("--commands needs capture, check or both", 2);
    } else if (a == "--threads") {
      o.threads = parse_uint("--threads", value(i));
    } else if (a == "--tmp") {
      o.tmp = value(i);
    } else if (a == "--trailsim") {
      o.trailsim = value(i);
    } else if (a == "-h" || a == "--help") {
      usage("", 0);
    } else if (!a.empty() && a[0] == '-') {
      usage(fmt::format("unknown option {}", a), 2);
    } else if (!scene_given) {
      o.scene = a;
      scene_given = true;
    } else {
      usage(fmt::format("one scene only, got '{}' too", a), 2);
    }
  }
  if (o.trailsim.empty()) {
    std::error_code ec;
    o.trailsim = (fs::read_symlink("/proc/self/exe", ec).parent_path() / "trailsim").string();
  }
  if (::access(o.trailsim.c_str(), X_OK) != 0) usage(fmt::format("{}: no trailsim program there (--trailsim)", o.trailsim), 2);
  if (!fs::exists(o.scene)) usage(fmt::format("{}: no such scene file", o.scene), 2);
  if (o.tmp.empty()) o.tmp = fs::temp_directory_path().string();
  if (!fs::is_directory(o.tmp)) usage(fmt::format("--tmp {}: not a folder", o.tmp), 2);
  return o;
}

struct Run {
  int exit_code = -1;
  long max_rss_kb = 0;  ///< ru_maxrss of the child: kilobytes on Linux
  double seconds = 0;
  std::string out;      ///< the child's standard output
};

/// Runs `args` (args[0] the program) with stdout to `out_file` and stderr to
/// `err_file`, and returns its exit code and peak resident set.
Run run_child(const std::vector<std::string>& args, const std::string& out_file, const std::string& err_file) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(fmt::format("fork failed: {}", std::strerror(errno)));
  if (pid == 0) {
    const int o = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (o < 0 || e < 0 || ::dup2(o, 1) < 0 || ::dup2(e, 2) < 0) ::_exit(126);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  struct rusage ru {};
  if (::wait4(pid, &status, 0, &ru) != pid) throw std::runtime_error(fmt::format("wait4 failed: {}", std::strerror(errno)));
  Run r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.max_rss_kb = ru.ru_maxrss;
  std::ifstream f(out_file);
  std::stringstream ss;
  ss << f.rdbuf();
  r.out = ss.str();
  return r;
}

std::string tail_of(const std::string& file) {
  std::ifstream f(file);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string s = ss.str();
  return s.size() > 2000 ? s.substr(s.size() - 2000) : s;
}

struct Row {
  std::string command;
  Point point;
  uint64_t rays = 0, not_generated = 0;
  long max_rss_kb = 0;
  double seconds = 0;
};

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  const std::string base = (fs::path(o.tmp) / fmt::format("bench_memory_{}", ::getpid())).string();
  const std::string out_file = base + ".out", err_file = base + ".err", trace = base + ".trace";
  std::vector<Row> rows;
  for (const std::string& command : o.commands) {
    for (const Point& p : o.points) {
      std::vector<std::string> args = {o.trailsim, command, o.scene, "--rays", o.rays, "--camera", o.camera,
                                       "--width", std::to_string(p.width), "--height", std::to_string(p.height),
                                       "--spp", std::to_string(p.spp), "--threads", std::to_string(o.threads),
                                       "--method", "hash", "--json"};
      if (command == "capture") {
        args.push_back("-o");
        args.push_back(trace);
      }
      std::fprintf(stderr, "bench_memory: %s %ux%u at %u spp...\n", command.c_str(), p.width, p.height, p.spp);
      const Run r = run_child(args, out_file, err_file);
      fs::remove(trace);
      // check exits 1 on a mismatch and still prints its JSON: its memory is
      // measured all the same.
      if (r.exit_code != 0 && !(command == "check" && r.exit_code == 1)) {
        std::fprintf(stderr, "bench_memory: error: %s exited with %d:\n%s\n", command.c_str(), r.exit_code,
                     tail_of(err_file).c_str());
        fs::remove(out_file);
        fs::remove(err_file);
        return 2;
      }
      Row row;
      row.command = command;
      row.point = p;
      row.max_rss_kb = r.max_rss_kb;
      row.seconds = r.seconds;
      try {
        const nlohmann::json j = nlohmann::json::parse(r.out);
        row.rays = j.at("rays").get<uint64_t>();
        row.not_generated = command == "capture" ? j.at("header").at("not_generated").get<uint64_t>()
                                                 : j.at("not_generated").get<uint64_t>();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_memory: error: %s printed no JSON with its ray count: %s\n", command.c_str(),
                     e.what());
        return 2;
      }
      rows.push_back(row);
    }
  }
  fs::remove(out_file);
  fs::remove(err_file);

  std::cout << fmt::format("peak resident memory (ru_maxrss), {} {} rays, camera {}, method hash, {} threads\n",
                           fs::path(o.scene).filename().string(), o.rays, o.camera, o.threads);
  std::cout << fmt::format("{:<8} {:>16} {:>11} {:>12} {:>12} {:>10}\n", "command", "image", "rays", "max RSS MiB",
                           "vs first", "seconds");
  for (const Row& r : rows) {
    const Row& first = *std::find_if(rows.begin(), rows.end(), [&](const Row& x) { return x.command == r.command; });
    std::cout << fmt::format("{:<8} {:>16} {:>11} {:>12.1f} {:>11.2f}x {:>10.1f}\n", r.command,
                             fmt::format("{}x{} {} spp", r.point.width, r.point.height, r.point.spp), r.rays,
                             double(r.max_rss_kb) / 1024.0, double(r.max_rss_kb) / double(first.max_rss_kb), r.seconds);
  }
  for (const Row& r : rows) {
    const nlohmann::json j = {{"bench", "memory"},
                              {"command", r.command},
                              {"scene", fs::path(o.scene).filename().string()},
                              {"ray_type", o.rays},
                              {"camera", o.camera},
                              {"method", "hash"},
                              {"width", r.point.width},
                              {"height", r.point.height},
                              {"spp", r.point.spp},
                              {"threads", o.threads},
                              {"rays", r.rays},
                              {"not_generated", r.not_generated},
                              {"max_rss_kb", r.max_rss_kb},
                              {"seconds", r.seconds},
                              {"trailsim", o.trailsim}};
    std::cout << "json: " << j.dump() << "\n";
  }
  return 0;
}
