#include "ref_embree_tree.hpp"

#include <algorithm>
#include <memory>
#include <new>
#include <stdexcept>
#include <vector>

#include <embree3/rtcore.h>

#include "build/prim_refs.hpp"
#include "bvh/bvh_scene.hpp"
#include "bvh/triangle_block.hpp"
#include "bvh/wide_node.hpp"
#include "meshquery/io.hpp"

namespace mqb {
namespace {

using Node = mq::detail::WideNode<8>;
using Block = mq::detail::TriangleBlock<8>;
using mq::detail::ChildRef;

constexpr unsigned kWidth = 8;
constexpr unsigned kMaxLeaf = 16;  // mq::BuildOptions::max_leaf_size's default: at most two blocks of 8

// Embree's builder hands back its tree through these callbacks; items live in its thread-local allocator until
// the RTCBVH is released.
struct Item {
  bool leaf;
};
struct InnerItem : Item {
  unsigned count = 0;
  const Item* children[kWidth] = {};
  RTCBounds bounds[kWidth] = {};
};
struct LeafItem : Item {
  unsigned count = 0;
  unsigned prims[RTC_BUILD_MAX_PRIMITIVES_PER_LEAF] = {};
  RTCBounds bounds{};  // of its primitives' boxes (used only when the root is a leaf)
};

void* create_node(RTCThreadLocalAllocator alloc, unsigned count, void*) {
  void* p = rtcThreadLocalAlloc(alloc, sizeof(InnerItem), 16);
  auto* node = new (p) InnerItem{};
  node->leaf = false;
  node->count = count;
  return node;
}

void set_children(void* node, void** children, unsigned count, void*) {
  auto* n = static_cast<InnerItem*>(node);
  for (unsigned i = 0; i < count; ++i) n->children[i] = static_cast<const Item*>(children[i]);
}

void set_bounds(void* node, const RTCBounds** bounds, unsigned count, void*) {
  auto* n = static_cast<InnerItem*>(node);
  for (unsigned i = 0; i < count; ++i) n->bounds[i] = *bounds[i];
}

void* create_leaf(RTCThreadLocalAllocator alloc, const RTCBuildPrimitive* prims, size_t count, void*) {
  void* p = rtcThreadLocalAlloc(alloc, sizeof(LeafItem), 16);
  auto* leaf = new (p) LeafItem{};
  leaf->leaf = true;
  leaf->count = static_cast<unsigned>(std::min<size_t>(count, RTC_BUILD_MAX_PRIMITIVES_PER_LEAF));
  RTCBounds b{mq::inf, mq::inf, mq::inf, 0, -mq::inf, -mq::inf, -mq::inf, 0};
  for (unsigned i = 0; i < leaf->count; ++i) {
    leaf->prims[i] = prims[i].primID;
    b.lower_x = std::min(b.lower_x, prims[i].lower_x), b.upper_x = std::max(b.upper_x, prims[i].upper_x);
    b.lower_y = std::min(b.lower_y, prims[i].lower_y), b.upper_y = std::max(b.upper_y, prims[i].upper_y);
    b.lower_z = std::min(b.lower_z, prims[i].lower_z), b.upper_z = std::max(b.upper_z, prims[i].upper_z);
  }
  leaf->bounds = b;
  return leaf;
}

// Copies Embree's tree into meshquery's layout: nodes in pre-order (children after their parent), each leaf's
// triangles in blocks of 8 in the order Embree listed them, padding lanes as the format wants them.
struct Copy {
  const mq::Mesh& mesh;
  std::vector<Node> nodes;
  std::vector<Block> blocks;

  std::uint32_t leaf_ref(const LeafItem& leaf) {
    if (leaf.count > kMaxLeaf) throw std::runtime_error("Embree tree: a leaf larger than the maximum leaf size");
    const auto first = static_cast<std::uint32_t>(blocks.size());
    for (unsigned begin = 0; begin < leaf.count; begin += kWidth) {
      Block b{};
      for (unsigned k = 0; k < kWidth; ++k) {
        const bool real = begin + k < leaf.count;
        const std::uint32_t prim = leaf.prims[real ? begin + k : begin];
        const mq::Triangle t = mesh.triangle(prim);
        b.v0_x[k] = t.v0.x, b.v0_y[k] = t.v0.y, b.v0_z[k] = t.v0.z;
        b.v1_x[k] = t.v1.x, b.v1_y[k] = t.v1.y, b.v1_z[k] = t.v1.z;
        b.v2_x[k] = t.v2.x, b.v2_y[k] = t.v2.y, b.v2_z[k] = t.v2.z;
        b.prim[k] = real ? prim : mq::invalid_prim;
      }
      blocks.push_back(b);
    }
    return ChildRef::make_leaf(first, static_cast<std::uint32_t>(blocks.size()) - first);
  }

  static void set_lane(Node& n, unsigned lane, const RTCBounds& b, std::uint32_t ref) {
    n.lo_x[lane] = b.lower_x, n.lo_y[lane] = b.lower_y, n.lo_z[lane] = b.lower_z;
    n.hi_x[lane] = b.upper_x, n.hi_y[lane] = b.upper_y, n.hi_z[lane] = b.upper_z;
    n.child[lane] = ref;
  }

  static Node empty_node() {
    Node n{};
    for (unsigned j = 0; j < kWidth; ++j) {
      n.lo_x[j] = n.lo_y[j] = n.lo_z[j] = mq::inf;
      n.hi_x[j] = n.hi_y[j] = n.hi_z[j] = -mq::inf;
      n.child[j] = ChildRef::empty;
    }
    return n;
  }

  std::uint32_t inner(const InnerItem& item) {
    const auto self = static_cast<std::uint32_t>(nodes.size());
    nodes.push_back(empty_node());
    for (unsigned lane = 0; lane < item.count; ++lane) {
      const Item* child = item.children[lane];
      const std::uint32_t ref = child->leaf ? leaf_ref(*static_cast<const LeafItem*>(child))
                                            : ChildRef::make_inner(inner(*static_cast<const InnerItem*>(child)));
      set_lane(nodes[self], lane, item.bounds[lane], ref);  // after the recursion: nodes may have moved
    }
    return self;
  }
};

RTCDevice device() {
  static RTCDevice d = [] {
    RTCDevice dev = rtcNewDevice(nullptr);
    if (!dev) throw std::runtime_error("Embree: rtcNewDevice failed");
    return dev;
  }();
  return d;
}

}  // namespace

mq::Scene embree_tree_scene(const mq::Mesh& mesh) {
  // The triangles meshquery's builder would use (the others never hit and are not stored).
  std::vector<RTCBuildPrimitive> prims;
  for (std::size_t i = 0; i < mesh.triangle_count(); ++i) {
    const mq::Triangle t = mesh.triangle(i);
    if (!mq::detail::is_buildable(t)) continue;
    RTCBuildPrimitive p{};
    p.lower_x = std::min({t.v0.x, t.v1.x, t.v2.x}), p.upper_x = std::max({t.v0.x, t.v1.x, t.v2.x});
    p.lower_y = std::min({t.v0.y, t.v1.y, t.v2.y}), p.upper_y = std::max({t.v0.y, t.v1.y, t.v2.y});
    p.lower_z = std::min({t.v0.z, t.v1.z, t.v2.z}), p.upper_z = std::max({t.v0.z, t.v1.z, t.v2.z});
    p.geomID = 0;
    p.primID = static_cast<unsigned>(i);
    prims.push_back(p);
  }
  auto copy = std::make_shared<Copy>(Copy{mesh, {}, {}});
  if (!prims.empty()) {
    RTCBVH bvh = rtcNewBVH(device());
    if (!bvh) throw std::runtime_error("Embree: rtcNewBVH failed");
    RTCBuildArguments args = rtcDefaultBuildArguments();
    args.buildQuality = RTC_BUILD_QUALITY_MEDIUM;  // binned SAH, Embree's default scene quality
    args.maxBranchingFactor = kWidth;
    args.maxDepth = 64;
    args.sahBlockSize = kWidth;  // leaves cost ceil(n / 8) triangle-block tests, as in meshquery's SAH
    args.minLeafSize = 1;
    args.maxLeafSize = kMaxLeaf;
    args.traversalCost = 1.0f;  // mq::BuildOptions' defaults
    args.intersectionCost = 1.0f;
    args.bvh = bvh;
    args.primitives = prims.data();
    args.primitiveCount = prims.size();
    args.primitiveArrayCapacity = prims.size();
    args.createNode = create_node;
    args.setNodeChildren = set_children;
    args.setNodeBounds = set_bounds;
    args.createLeaf = create_leaf;
    const Item* root = static_cast<const Item*>(rtcBuildBVH(&args));
    if (!root || rtcGetDeviceError(device()) != RTC_ERROR_NONE) {
      rtcReleaseBVH(bvh);
      throw std::runtime_error("Embree: rtcBuildBVH failed");
    }
    try {
      if (root->leaf) {  // one leaf: under a root node of one lane
        const auto& leaf = *static_cast<const LeafItem*>(root);
        copy->nodes.push_back(Copy::empty_node());
        Copy::set_lane(copy->nodes[0], 0, leaf.bounds, copy->leaf_ref(leaf));
      } else {
        copy->inner(*static_cast<const InnerItem*>(root));
      }
    } catch (...) {
      rtcReleaseBVH(bvh);
      throw;
    }
    rtcReleaseBVH(bvh);
  }
  mq::detail::BvhArrays<8> arrays{copy->nodes, copy->blocks, copy, mq::BuildOptions{.width = 8}, 0.0};
  const mq::Scene unchecked(std::make_shared<const mq::detail::BvhScene<8>>(mesh, std::move(arrays)));
  // The full validation level proves the copy a valid tree before any ray is traced on it.
  try {
    return mq::load_scene_from_memory(mq::serialize_scene(unchecked), "embree tree",
                                      {.validation = mq::Validation::full, .threads = 0});
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("Embree tree: the copy does not validate: ") + e.what());
  }
}

}  // namespace mqb
