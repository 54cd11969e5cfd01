// Links meshquery::import from the installed package: importing a missing file must give mq::Error.
#include <meshquery/meshquery.hpp>

#include <cstdio>

int main() {
  try {
    (void)mq::import_mesh("/nonexistent/file.obj");
  } catch (const mq::Error& e) {
    std::printf("consumer_import: %s\n", e.what());
    return 0;
  }
  return 1;
}
