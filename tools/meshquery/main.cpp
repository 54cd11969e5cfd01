// meshquery: the command-line face of the engine. Exit codes: 0 success, 1 bad file or data (or any engine error),
// 2 usage error. Errors go to stderr as "meshquery: error: <what, which file, where>".
#include <cstdio>
#include <exception>
#include <new>

#include "cli.hpp"

namespace {

int fail(int code, const char* what) {
  std::fflush(stdout);
  std::fprintf(stderr, "meshquery: error: %s\n", what);
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"meshquery: closest points, watertight ray hits and mesh-mesh intersections on triangle meshes.\n"
               "SCENE arguments are mesh files (OFF, OBJ, PLY, STL, glTF, ...) or tree files written by `build`."};
  app.require_subcommand(1);
  mqcli::add_build_command(app);
  mqcli::add_info_command(app);
  mqcli::add_trace_command(app);
  mqcli::add_closest_command(app);
  mqcli::add_collide_command(app);
  mqcli::add_render_command(app);
  try {
    app.parse(argc, argv);  // runs the chosen command's callback
  } catch (const CLI::Success& e) {
    return app.exit(e);  // --help
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the message and the usage hint
    return 2;
  } catch (const mqcli::UsageError& e) {
    std::fprintf(stderr, "meshquery: usage error: %s\nRun with --help for more information.\n", e.what());
    return 2;
  } catch (const mq::Error& e) {
    return fail(1, e.what());
  } catch (const std::bad_alloc&) {
    return fail(1, "out of memory");
  } catch (const std::exception& e) {
    return fail(1, e.what());
  }
  return 0;
}
