#include "keepout/selection/lasso_json.h"

#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout {
namespace {

TEST(LassoJsonTest, RoundTripsExactly) {
  const Lasso lasso =
      Lasso::FromVertices({{0.1, 0.2}, {100.123456789012, 3.5}, {50, 80.000000001}});
  const Lasso back = ParseLassoJson(FormatLassoJson(lasso));
  EXPECT_EQ(back.vertices(), lasso.vertices());
}

TEST(LassoJsonTest, ReadsTheDocumentedLayout) {
  const Lasso lasso =
      ParseLassoJson(R"({"vertices": [[10, 10], [200, 15.5], [120, 300]], "note": "ignored"})");
  EXPECT_EQ(lasso.size(), 3u);
  EXPECT_EQ(lasso.vertices()[1], Eigen::Vector2d(200, 15.5));
}

TEST(LassoJsonTest, BadFilesSayWhat) {
  auto expect_error = [](const std::string& text, const std::string& words) {
    try {
      ParseLassoJson(text, "l.json");
      ADD_FAILURE() << "expected an error containing " << words;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).rfind("l.json: ", 0), 0u) << e.what();
    }
  };
  expect_error("{\"vertices\": [[1, 2], [3, 4]", "not valid JSON");
  expect_error("[[1, 2], [3, 4], [5, 6]]", "expected an object");
  expect_error("{\"vertices\": 3}", "must be an array");
  // A number beyond double is nlohmann's out_of_range, not a parse error: it was "internal error".
  expect_error("{\"vertices\": [[1, 1], [1e400, 2], [3, 5]]}", "number overflow parsing '1e400'");
  expect_error("{\"vertices\": [[1, 2], [3], [5, 6]]}", "vertex 1 is [3]");
  expect_error("{\"vertices\": [[1, 2], [\"a\", 4], [5, 6]]}", "vertex 1");
  expect_error("{\"vertices\": [[1, 2], [3, 4]]}", "2 distinct vertices");
  expect_error("{\"vertices\": [[0, 0], [1, 1], [2, 2]]}", "almost no area");
}

}  // namespace
}  // namespace keepout
