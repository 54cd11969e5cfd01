#pragma once
// The type a doctest TEST_CASE_TEMPLATE takes for a BVH or SIMD width: Width<4>, Width<8>; the test reads
// T::value. Test names print it as "Width<4>" rather than the std::integral_constant it is.
#include <doctest/doctest.h>

#include <type_traits>

namespace mq::test {

/// A width as a type, for tests templated over widths.
template <int N>
using Width = std::integral_constant<int, N>;

}  // namespace mq::test

TYPE_TO_STRING_AS("Width<4>", mq::test::Width<4>);
TYPE_TO_STRING_AS("Width<8>", mq::test::Width<8>);
