// meshquery render [SCENE] -o IMAGE.png [--size WxH] [--threads N] [camera and shading options]
// Ray-casts SCENE (or the embedded default scene) with one primary ray per pixel, shades by ambient occlusion plus a
// shadowed key light (or by normal), writes a PNG and reports Mrays/s over all rays traced.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>

#include "camera.hpp"
#include "cli.hpp"
#include "default_scene.hpp"
#include "png_writer.hpp"

namespace mqcli {
namespace {

struct RenderArgs {
  std::string validate = "integrity";
  std::string scene, output, size = "1024x768", shade = "ao", structure, kernel = "auto";
  std::vector<float> eye, target, up;
  float fov = 40.0f, ao_radius = 0.15f;
  int ao_samples = 8, threads = 0;
};

void parse_size(const std::string& s, int& w, int& h) {
  const auto x = s.find('x');
  try {
    std::size_t used_w = 0, used_h = 0;
    if (x == std::string::npos) throw std::invalid_argument("no x");
    w = std::stoi(s.substr(0, x), &used_w);
    h = std::stoi(s.substr(x + 1), &used_h);
    if (used_w != x || used_h != s.size() - x - 1) throw std::invalid_argument("junk");
  } catch (const std::exception&) {
    throw UsageError("--size must look like 1024x768, got '" + s + "'");
  }
  if (w < 1 || h < 1 || w > 16384 || h > 16384) throw UsageError("--size: width and height must be in 1..16384");
}

mq::Vec3 vec(const std::vector<float>& v) { return {v[0], v[1], v[2]}; }

// A small integer hash (Wang/Jenkins style mixing) for per-pixel, per-sample random numbers: no shared state, so
// the image does not depend on the thread count.
float random01(std::uint32_t a, std::uint32_t b) {
  std::uint32_t h = a * 0x9E3779B1u ^ (b + 0x7F4A7C15u) * 0x85EBCA77u;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return static_cast<float>(h >> 8) * (1.0f / 16777216.0f);
}

// Cosine-weighted direction around unit normal n (Malley's method: a uniform disk sample lifted to the hemisphere).
mq::Vec3 cosine_direction(mq::Vec3 n, float u1, float u2) {
  const mq::Vec3 a = std::fabs(n.x) > 0.9f ? mq::Vec3{0, 1, 0} : mq::Vec3{1, 0, 0};
  const mq::Vec3 t = normalize(mq::cross(a, n)), b = mq::cross(n, t);
  const float r = std::sqrt(u1), phi = 2.0f * std::numbers::pi_v<float> * u2;
  return normalize(t * (r * std::cos(phi)) + b * (r * std::sin(phi)) + n * std::sqrt(std::max(0.0f, 1.0f - u1)));
}

std::uint8_t to_byte(float c) { return static_cast<std::uint8_t>(std::clamp(std::sqrt(c), 0.0f, 1.0f) * 255.0f + 0.5f); }

// The box the camera frames: the finite triangles' bounds, or the unit cube around the origin when there is none.
mq::Aabb framed_bounds(const mq::Mesh& mesh) {
  const mq::Aabb box = summarize(mesh).bounds;
  return box.is_empty() ? mq::Aabb{{-1, -1, -1}, {1, 1, 1}} : box;
}

Camera make_camera(const RenderArgs& a, const mq::Aabb& box, bool default_scene) {
  Camera cam = Camera::framing(box, {0.55f, 0.42f, 1.0f}, a.fov);
  if (default_scene) {  // closer than a framing of the whole ground plane
    cam.eye = {6.5f, 4.2f, 8.5f};
    cam.target = {0.0f, 0.9f, 0.0f};
  }
  if (!a.target.empty()) cam.target = vec(a.target);
  if (!a.eye.empty()) cam.eye = vec(a.eye);
  if (!a.up.empty()) cam.up = vec(a.up);
  const mq::Vec3 forward = cam.target - cam.eye;
  if (!mq::is_finite(cam.eye) || !mq::is_finite(cam.target) || mq::length(forward) == 0.0f)
    throw UsageError("--eye and --target must be finite and distinct");
  if (mq::length(mq::cross(normalize(forward), normalize(cam.up))) < 1e-4f)
    throw UsageError("--up must not be parallel to the viewing direction");
  return cam;
}

void run_render(const RenderArgs& a) {
  int width = 0, height = 0;
  parse_size(a.size, width, height);
  if (!(a.fov > 0.0f && a.fov < 180.0f)) throw UsageError("--fov must be in (0, 180) degrees");
  if (!(a.ao_radius > 0.0f)) throw UsageError("--ao-radius must be > 0");
  const mq::BuildOptions build = scene_build_options(a.structure, a.threads);
  const mq::QueryOptions query{mq::parse_kernel(a.kernel), a.threads};

  OpenedScene s;
  if (a.scene.empty()) {
    const auto start = std::chrono::steady_clock::now();
    s.scene = build_with_progress(default_scene(), build);
    s.seconds = seconds_since(start);
  } else {
    s = open_scene(a.scene, build, a.structure, validation_of(a.validate));
  }
  const mq::Mesh& mesh = s.scene.mesh();
  const mq::Aabb box = framed_bounds(mesh);
  const float radius = 0.5f * mq::length(box.extent());
  const Camera cam = make_camera(a, box, a.scene.empty());

  // Primary rays.
  const std::vector<mq::Ray> primary = cam.primary_rays(width, height);
  std::vector<mq::Hit> hits(primary.size());
  auto start = std::chrono::steady_clock::now();
  s.scene.intersect(primary, hits, query);
  double seconds = seconds_since(start);

  // Surface normals (facing the camera) and secondary rays: ao_samples AO rays plus one shadow ray per hit.
  const bool ao = a.shade == "ao";
  const mq::Vec3 light = normalize({-0.5f, 1.0f, 0.45f});
  std::vector<mq::Vec3> normal(primary.size());
  std::vector<mq::Ray> secondary;
  std::vector<std::uint32_t> first_secondary(primary.size(), 0);
  for (std::size_t i = 0; i < primary.size(); ++i) {
    if (!hits[i].is_hit()) continue;
    const mq::Triangle t = mesh.triangle(hits[i].prim);
    mq::Vec3 n = normalize(mq::cross(t.v1 - t.v0, t.v2 - t.v0));
    if (mq::dot(n, primary[i].direction) > 0) n = -n;
    normal[i] = n;
    if (!ao) continue;
    first_secondary[i] = static_cast<std::uint32_t>(secondary.size());
    const mq::Vec3 p = primary[i].origin + primary[i].direction * hits[i].t + n * (2e-4f * radius);
    // Stratified samples (k + r) / N in one dimension, a golden-ratio sequence in the other, both rotated by a
    // per-pixel random offset (Cranley-Patterson rotation): far less noise than independent samples.
    const auto pixel = static_cast<std::uint32_t>(i);
    const float r1 = random01(pixel, 0), r2 = random01(pixel, 1);
    for (int k = 0; k < a.ao_samples; ++k) {
      const float u1 = (static_cast<float>(k) + r1) / static_cast<float>(a.ao_samples);
      const float g = static_cast<float>(k) * 0.618034f + r2;
      const mq::Vec3 d = cosine_direction(n, std::min(u1, 0.999999f), g - std::floor(g));
      secondary.push_back({p, d, 0.0f, a.ao_radius * radius});
    }
    secondary.push_back({p, light, 0.0f, mq::inf});
  }
  std::vector<std::uint8_t> blocked(secondary.size());
  start = std::chrono::steady_clock::now();
  s.scene.occluded(secondary, blocked, query);
  seconds += seconds_since(start);

  // Shade.
  std::vector<std::uint8_t> rgb(primary.size() * 3);
  for (std::size_t i = 0; i < primary.size(); ++i) {
    float c[3];
    if (!hits[i].is_hit()) {
      const float sky = 0.5f + 0.5f * primary[i].direction.y;
      c[0] = 0.55f + 0.25f * sky, c[1] = 0.65f + 0.2f * sky, c[2] = 0.85f + 0.1f * sky;
    } else if (!ao) {
      c[0] = 0.5f + 0.5f * normal[i].x, c[1] = 0.5f + 0.5f * normal[i].y, c[2] = 0.5f + 0.5f * normal[i].z;
    } else {
      const std::uint8_t* b = &blocked[first_secondary[i]];
      int open = 0;
      for (int k = 0; k < a.ao_samples; ++k) open += b[k] == 0;
      const float occlusion = a.ao_samples > 0 ? static_cast<float>(open) / a.ao_samples : 1.0f;
      const float direct = b[a.ao_samples] ? 0.0f : std::max(0.0f, mq::dot(normal[i], light));
      const float lit = occlusion * (0.35f + 0.65f * direct);
      const mq::Vec3 n = normal[i];
      c[0] = lit * (0.70f + 0.15f * n.x), c[1] = lit * (0.72f + 0.1f * n.y), c[2] = lit * (0.75f + 0.15f * n.z);
    }
    for (int k = 0; k < 3; ++k) rgb[3 * i + k] = to_byte(c[k]);
  }
  write_png(a.output, width, height, rgb);

  const std::size_t rays = primary.size() + secondary.size();
  std::printf("rendered %dx%d of %s (%zu triangles): %zu rays (%zu primary, %zu occlusion) in %.3f s = %.2f Mrays/s,"
              " wrote %s\n", width, height, a.scene.empty() ? "the default scene" : a.scene.c_str(),
              mesh.triangle_count(), rays, primary.size(), secondary.size(), seconds,
              millions_per_second(rays, seconds), a.output.c_str());
  JsonReport r("render");
  r.add_run(rays, seconds, a.threads).add_origin(s);
  r.add("mrays_per_second", millions_per_second(rays, seconds));
  r.add("primary_rays", static_cast<std::uint64_t>(primary.size()));
  r.add("occlusion_rays", static_cast<std::uint64_t>(secondary.size()));
  r.add("width", width).add("height", height).add("triangles", static_cast<std::uint64_t>(mesh.triangle_count()));
  r.add("shade", a.shade).add("structure", mq::to_string(s.scene.structure())).add("output", a.output);
  r.print();
}

}  // namespace

void add_render_command(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand("render", "Ray-cast SCENE (default: an embedded demo scene) into a PNG");
  cmd->add_option("SCENE", args->scene, "mesh or tree file (omit for the embedded default scene)");
  cmd->add_option("-o,--output", args->output, "output PNG file")->required();
  cmd->add_option("--size", args->size, "image size WxH (default 1024x768)");
  cmd->add_option("--shade", args->shade, "ao: ambient occlusion + shadowed key light; normal: normal colours")
      ->check(CLI::IsMember({"ao", "normal"}));
  cmd->add_option("--ao-samples", args->ao_samples, "AO rays per pixel (default 8)")->check(CLI::Range(0, 256));
  cmd->add_option("--ao-radius", args->ao_radius, "AO ray length as a fraction of the scene radius (default 0.15)");
  cmd->add_option("--eye", args->eye, "camera position x y z (default: framing the scene)")->expected(3);
  cmd->add_option("--target", args->target, "point looked at x y z (default: the scene centre)")->expected(3);
  cmd->add_option("--up", args->up, "up direction x y z (default 0 1 0)")->expected(3);
  cmd->add_option("--fov", args->fov, "vertical field of view in degrees (default 40)");
  add_kernel_option(*cmd, args->kernel);
  add_structure_option(*cmd, args->structure);
  add_validate_option(*cmd, args->validate);
  add_threads_option(*cmd, args->threads);
  cmd->callback([args] { run_render(*args); });
}

}  // namespace mqcli
