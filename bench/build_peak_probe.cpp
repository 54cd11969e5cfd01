#include "build_peak_probe.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <sstream>

#include "bench_context.hpp"
#include "bench_memory.hpp"

extern char** environ;

namespace mqb {

BuildPeak measure_build_peak(const std::string& scene, int width, int threads) {
  BuildPeak out;
  const std::string flag = "--mq_build_peak=" + scene + "," + std::to_string(width) + "," + std::to_string(threads);
  int fds[2];
  if (pipe(fds) != 0) return out.error = "pipe failed", out;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  char exe[] = "/proc/self/exe";
  std::string arg1 = flag;
  char* argv[] = {exe, arg1.data(), nullptr};
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe, &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  std::string text;
  if (rc == 0) {
    char buf[512];
    for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) text.append(buf, std::size_t(n));
  }
  close(fds[0]);
  if (rc != 0) return out.error = "posix_spawn failed", out;
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return out.error = "probe process failed: " + text, out;
  std::istringstream in(text);
  std::string key;
  while (in >> key) {
    if (key == "peak_bytes") in >> out.peak_bytes;
    else if (key == "mesh_bytes") in >> out.mesh_bytes;
    else if (key == "tree_bytes") in >> out.tree_bytes;
  }
  out.ok = out.peak_bytes != 0 && out.tree_bytes != 0;
  if (!out.ok) out.error = "unreadable probe report: " + text;
  return out;
}

int run_build_peak_probe(const std::string& spec) {
  std::string scene;
  int width = 0, threads = 0;
  {
    std::istringstream in(spec);
    std::getline(in, scene, ',');
    char comma = 0;
    in >> width >> comma >> threads;
    if (scene.empty() || (width != 4 && width != 8) || threads < 0) {
      std::fprintf(stderr, "meshquery_bench: bad --mq_build_peak=%s (want scene,width,threads)\n", spec.c_str());
      return 2;
    }
  }
  try {
    const mq::Mesh& mesh = mq_mesh(scene);
    const mq::BuildOptions opt{.structure = mq::Structure::bvh, .width = width, .threads = threads};
    if (!reset_peak_rss()) {
      std::fprintf(stderr, "meshquery_bench: cannot reset the peak RSS (/proc/self/clear_refs)\n");
      return 1;
    }
    const std::uint64_t mesh_bytes = proc_status_bytes("VmRSS:");
    const mq::Scene built = mq::Scene::build(mesh, opt);
    std::printf("peak_bytes %llu mesh_bytes %llu tree_bytes %llu\n",
                static_cast<unsigned long long>(proc_status_bytes("VmHWM:")),
                static_cast<unsigned long long>(mesh_bytes), static_cast<unsigned long long>(built.stats().bytes));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "meshquery_bench: probe failed: %s\n", e.what());
    return 1;
  }
}

}  // namespace mqb
