// A program outside the meshquery tree that uses only the installed package.
#include <meshquery/meshquery.hpp>

#include <cstdio>

int main() {
  const mq::Vec3 corners[] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mq::Mesh mesh = mq::Mesh::from_soup(corners);
  if (mesh.triangle_count() != 1) return 1;
  mq::BuildOptions options;
  options.validate();
  std::printf("consumer: %zu triangle(s), structure %s\n", mesh.triangle_count(), mq::to_string(options.structure));
  return 0;
}
