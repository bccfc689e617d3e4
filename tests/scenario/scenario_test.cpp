#include "scenario/scenario.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <tuple>

#include "build/case_builder.hpp"
#include "build/geometry.hpp"
#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave::scenario {
namespace {

bool hasError(const Translation& t, const std::string& field, const std::string& words = "") {
  for (const FieldError& e : t.errors)
    if (e.field == field && e.message.find(words) != std::string::npos) return true;
  return false;
}

Translation fromJson(const std::string& json) {
  v1::Scenario s;
  std::string error;
  if (!parseJson(json, s, error)) {
    Translation t;
    t.errors.push_back({"file", error});
    return t;
  }
  return translate(s);
}

const char* kValid = R"({
  "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 1, "z": 1}},
  "materials": [{"name": "water", "density": 1000}],
  "fluids": [{"rectangle": {"lower": {"x": 0, "z": 0}, "upper": {"x": 0.5, "z": 0.5}}}],
  "numerics": {"dx": 0.02, "duration": 1}
})";

// Sets the `target`-th double (or float) field that `m` and its messages
// have set, in the order of protobuf's ListFields, to `v`; counts them in
// `seen`. Returns the path of the field it set ("" if there are fewer).
std::string setNthNumber(google::protobuf::Message& m, int target, double v, int& seen,
                         const std::string& path = "") {
  using google::protobuf::FieldDescriptor;
  const google::protobuf::Reflection* r = m.GetReflection();
  std::vector<const FieldDescriptor*> fields;
  r->ListFields(m, &fields);
  for (const FieldDescriptor* fd : fields) {
    const std::string f = path.empty() ? fd->name() : path + "." + fd->name();
    const int n = fd->is_repeated() ? r->FieldSize(m, fd) : 1;
    for (int k = 0; k < n; ++k) {
      const std::string fk = fd->is_repeated() ? f + "[" + std::to_string(k) + "]" : f;
      if (fd->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
        google::protobuf::Message* sub =
            fd->is_repeated() ? r->MutableRepeatedMessage(&m, fd, k) : r->MutableMessage(&m, fd);
        const std::string got = setNthNumber(*sub, target, v, seen, fk);
        if (!got.empty()) return got;
      } else if (fd->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE ||
                 fd->cpp_type() == FieldDescriptor::CPPTYPE_FLOAT) {
        if (seen++ != target) continue;
        if (fd->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) {
          if (fd->is_repeated())
            r->SetRepeatedDouble(&m, fd, k, v);
          else
            r->SetDouble(&m, fd, v);
        } else {
          if (fd->is_repeated())
            r->SetRepeatedFloat(&m, fd, k, static_cast<float>(v));
          else
            r->SetFloat(&m, fd, static_cast<float>(v));
        }
        return fk;
      }
    }
  }
  return "";
}

// Every number of every case file in cases/, made NaN, +inf or -inf in turn
// (case files may say "NaN" and "Infinity"), is refused: before 2026-12-25 a
// NaN passed in a terrain point (the run's set-up failed with "cannot create
// std::vector larger than max_size()"), a slide polygon's vertex and a
// run-up line's point (found by feeding slidewave-run --validate mutated
// case files). The error names a field of the path it was put in (a NaN
// point may be refused by the polygon or line it belongs to).
TEST(Scenario, NoNumberOfACaseFileMayBeNaNOrInfinite) {
  int files = 0, numbers = 0;
  for (const auto& e : std::filesystem::directory_iterator(testing::sourcePath("cases"))) {
    if (e.path().extension() != ".json") continue;
    v1::Scenario base;
    ASSERT_TRUE(readCaseFile(e.path().string(), base).empty()) << e.path();
    ++files;
    for (int target = 0;; ++target) {
      std::string path;
      for (const double v :
           {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
            -std::numeric_limits<double>::infinity()}) {
        v1::Scenario s = base;
        int seen = 0;
        path = setNthNumber(s, target, v, seen);
        if (path.empty()) break;
        const Translation t = translate(s);
        EXPECT_FALSE(t.ok()) << e.path().filename() << ": " << path << " = " << v
                             << " was accepted";
      }
      if (path.empty()) break;
      ++numbers;
    }
  }
  EXPECT_GE(files, 9);
  EXPECT_GT(numbers, 500);  // (1,553 when this was written)
}

// Every case file in cases/, so that a new one cannot be added broken.
TEST(Scenario, RepositoryCasesAreValid) {
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(testing::sourcePath("cases"))) {
    if (e.path().extension() != ".json") continue;
    const Translation t = loadCaseFile(e.path().string());
    EXPECT_TRUE(t.ok()) << e.path() << ":\n" << formatErrors(t.errors);
    ++files;
  }
  EXPECT_GE(files, 9);
}

TEST(Scenario, DefaultsAreFilledIn) {
  const Translation t = fromJson(kValid);
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  EXPECT_EQ(t.spec.numerics.h_over_dx, 1.5);
  EXPECT_EQ(t.spec.numerics.alpha, 0.2);
  EXPECT_EQ(t.spec.numerics.delta, 0.1);
  EXPECT_EQ(t.spec.numerics.diffusion, DiffusionKind::kFourtakas);
  EXPECT_EQ(t.spec.numerics.gravity[1], -9.81);
  EXPECT_EQ(t.spec.domain.walls[0], WallKind::kFreeSlip);
  EXPECT_EQ(t.spec.domain.walls[3], WallKind::kOpen);
  EXPECT_EQ(t.spec.materials[0].viscosity, 1e-3);
}

TEST(Scenario, ErrorsNameTheFieldAndTheRange) {
  std::string j = kValid;
  j.replace(j.find("\"dx\": 0.02"), 10, "\"dx\": -1");
  Translation t = fromJson(j);
  EXPECT_TRUE(hasError(t, "numerics.dx", "must be in (0")) << formatErrors(t.errors);

  j = kValid;
  j.replace(j.find("\"duration\": 1"), 13, "\"duration\": 0, \"alpha\": 3");
  t = fromJson(j);
  EXPECT_TRUE(hasError(t, "numerics.duration")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "numerics.alpha", "(0, 1]")) << formatErrors(t.errors);

  // A checkpoint interval that would write more than 10,000 checkpoints (one
  // of 1e-300 s once hung the run, from scripts/fuzz-cases).
  j = kValid;
  j.replace(j.rfind('}'), 1, R"(, "output": {"checkpoint_interval": 1e-300}})");
  t = fromJson(j);
  EXPECT_TRUE(hasError(t, "output.checkpoint_interval", "more than 10000 checkpoints"))
      << formatErrors(t.errors);
}

// Names go into the result's comma-separated lists (materials, run-up
// banks, bodies; docs/output-format.md) and into the command line's tables:
// a comma in a name would shift every name after it in a reader's list.
TEST(Scenario, NamesWithCommasOrControlCharactersAreRefused) {
  v1::Scenario s;
  std::string error;
  ASSERT_TRUE(parseJson(kValid, s, error)) << error;
  ASSERT_TRUE(translate(s).ok());
  v1::Scenario bad = s;
  bad.mutable_materials(0)->set_name("water, fresh");
  bad.set_name("line one\nline two");
  bad.add_materials()->set_name(std::string(65, 'm'));
  bad.mutable_probes()->add_runup()->set_name("a,b");
  bad.mutable_probes()->add_gauges()->set_name("g\t1");
  bad.set_description(std::string(100001, 'd'));
  const Translation t = translate(bad);
  EXPECT_TRUE(hasError(t, "materials[0].name", "'water, fresh' must not hold a comma"))
      << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "name", "control characters")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "materials[1].name", "has 65 characters, at most 64"))
      << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "probes.runup[0].name", "must not hold a comma"))
      << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "probes.gauges[0].name", "control characters")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "description", "at most 100000")) << formatErrors(t.errors);
  // The scenario's own name may hold commas and spaces, 256 characters of them.
  v1::Scenario fine = s;
  fine.set_name("Pontesei, 787 m " + std::string(240, 'x'));
  fine.mutable_materials(0)->set_name("x = 1 m (toe)");
  EXPECT_TRUE(translate(fine).ok()) << formatErrors(translate(fine).errors);
  fine.set_name(std::string(257, 'n'));
  EXPECT_TRUE(hasError(translate(fine), "name", "has 257 characters, at most 256"));
}

// slidewave-run --resume continues a checkpoint only with the case the
// result was started with (its scenario_json).
TEST(Scenario, ADifferentCaseIsToldFromTheSameOneWrittenOtherwise) {
  const std::string relaid = R"({"numerics": {"duration": 1, "dx": 0.02},
    "fluids": [{"rectangle": {"upper": {"z": 0.5, "x": 0.5}, "lower": {"z": 0, "x": 0}}}],
    "description": "other words",
    "materials": [{"density": 1000, "name": "water"}],
    "domain": {"upper": {"z": 1, "x": 1}, "lower": {"z": 0, "x": 0}}})";
  EXPECT_EQ(scenarioDifference(kValid, kValid), "");
  EXPECT_EQ(scenarioDifference(kValid, relaid), "");  // order, spacing, description
  std::string other = kValid;
  other.replace(other.find("0.02"), 4, "0.04");
  const std::string d = scenarioDifference(kValid, other);
  EXPECT_NE(d.find("numerics.dx"), std::string::npos) << d;
  EXPECT_EQ(d.find("ignored"), std::string::npos) << d;
  EXPECT_NE(scenarioDifference(kValid, "{not json").find("does not parse"), std::string::npos);
  // Nothing recorded to compare with: results written by tests, older tools.
  EXPECT_EQ(scenarioDifference("{}", other), "");
  EXPECT_EQ(scenarioDifference("", other), "");
}

// --extend: the stored case with a longer duration and nothing else; what
// stands in the way is named.
TEST(Scenario, AnExtensionIsTheSameCaseWithALongerDuration) {
  std::string longer = kValid;
  longer.replace(longer.find("\"duration\": 1"), 13, "\"duration\": 3");
  ASSERT_NE(longer, kValid);
  EXPECT_EQ(extensionDifference(kValid, longer), "");
  EXPECT_NE(scenarioDifference(kValid, longer).find("numerics.duration"), std::string::npos);
  const std::string same = extensionDifference(kValid, kValid);
  EXPECT_NE(same.find("numerics.duration: is 1 s, must be longer than the run's 1 s"),
            std::string::npos)
      << same;
  EXPECT_NE(extensionDifference(longer, kValid).find("must be longer"), std::string::npos);
  std::string other = longer;
  other.replace(other.find("0.02"), 4, "0.04");
  const std::string d = extensionDifference(kValid, other);
  EXPECT_NE(d.find("numerics.dx"), std::string::npos) << d;
  EXPECT_EQ(d.find("duration"), std::string::npos) << d;
  EXPECT_NE(extensionDifference("{}", longer).find("does not record the case"), std::string::npos);
  EXPECT_NE(extensionDifference(kValid, "{not json").find("does not parse"), std::string::npos);
  // A run stopped before its end (a cancelled job) may be finished: its own
  // duration or a longer one, not a shorter one; other fields still count.
  v1::Scenario a, b, c, o;
  std::string error;
  ASSERT_TRUE(parseJson(kValid, a, error)) << error;
  ASSERT_TRUE(parseJson(longer, b, error)) << error;
  ASSERT_TRUE(parseJson(other, o, error)) << error;
  EXPECT_EQ(extensionDifference(a, a, true), "");
  EXPECT_EQ(extensionDifference(a, b, true), "");
  EXPECT_NE(extensionDifference(a, a).find("must be longer"), std::string::npos);
  const std::string shorter = extensionDifference(b, a, true);
  EXPECT_NE(shorter.find("numerics.duration: is 1 s, must be at least the run's 3 s to finish it"),
            std::string::npos)
      << shorter;
  EXPECT_NE(extensionDifference(a, o, true).find("numerics.dx"), std::string::npos);
  c = a;
  c.mutable_numerics()->set_duration(std::nan(""));
  EXPECT_NE(extensionDifference(a, c, true).find("numerics.duration"), std::string::npos);
}

// Enum values this build does not know (sent in binary by a newer client;
// proto3 keeps them) are refused naming the field, not taken for the
// default; WALL_CONTROLLED_SLIP is a terrain condition, not a domain side.
TEST(Scenario, UnknownEnumValuesNameTheField) {
  v1::Scenario s;
  std::string error;
  ASSERT_TRUE(parseJson(kValid, s, error)) << error;
  ASSERT_TRUE(translate(s).ok());
  v1::Scenario bad = s;
  bad.mutable_numerics()->set_kernel(static_cast<v1::Kernel>(7));
  bad.mutable_numerics()->set_density_diffusion(static_cast<v1::DensityDiffusion>(9));
  bad.mutable_materials(0)->set_eos(static_cast<v1::EquationOfState>(5));
  bad.mutable_domain()->set_left(static_cast<v1::Wall>(42));
  bad.mutable_domain()->set_top(v1::WALL_CONTROLLED_SLIP);
  const Translation t = translate(bad);
  EXPECT_TRUE(hasError(t, "numerics.kernel", "(7 given)")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "numerics.density_diffusion", "(9 given)")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "materials[0].eos", "(5 given)")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "domain.left", "(42 given)")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "domain.top", "(5 given)")) << formatErrors(t.errors);
  EXPECT_FALSE(hasError(t, "domain.right")) << formatErrors(t.errors);
}

// A scenario with one rigid body; `body` is the JSON of bodies[0].
Translation withBody(const std::string& body) {
  std::string j = kValid;
  j.replace(j.rfind('}'), 1, ", \"bodies\": [" + body + "]}");
  return fromJson(j);
}

TEST(Scenario, RigidBodiesAreTranslatedWithDefaults) {
  Translation t =
      withBody(R"({"shapes": [{"circle": {"center": {"x": 0.5, "z": 0.7}, "radius": 0.1}}],
                               "density": 2700, "fix_rotation": true, "axis": {"z": 1}})");
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  ASSERT_EQ(t.spec.bodies.size(), 1u);
  const RigidBody& b = t.spec.bodies[0];
  EXPECT_EQ(b.name, "body0");
  EXPECT_EQ(b.model, BodyModel::kBoundary);
  EXPECT_EQ(b.shapes[0].kind, ShapeKind::kCircle);
  EXPECT_EQ(b.density, 2700.0);
  EXPECT_TRUE(b.fix_rotation);
  EXPECT_EQ(b.axis, Vec(0.0, 1.0));
  EXPECT_FALSE(b.no_slip);
  EXPECT_EQ(b.friction, 0.5);
  // The builder makes its particles and leaves the fluid out of it.
  const BuiltCase built = buildCase(t.spec);
  EXPECT_FALSE(built.bodies.empty());
  EXPECT_NEAR(built.bodies.info()[0].mass, 2700.0 * M_PI * 0.01, 1e-9);
}

// A body at or above the sound speed is refused, naming the field that
// makes it so: scripts/fuzz-cases gave the block a spin of 2^63 rad/s, which
// was accepted and ran steps of 1.5e-21 s.
TEST(Scenario, ABodyAtTheSoundSpeedIsRefused) {
  const std::string box =
      R"({"box": {"center": {"x": 0.5, "z": 0.75}, "width": 0.2, "height": 0.1}})";
  auto withSpin = [&](const std::string& spin) {
    return withBody("{\"shapes\": [" + box + "], \"density\": 1000, \"spin\": " + spin + "}");
  };
  // c = 10 sqrt(g 0.5 m) = 22.1 m/s; some point of the box is 0.1 m or more
  // from its centre: 100 rad/s moves it at 10 m/s or more, 300 at 30.
  EXPECT_TRUE(withSpin("100").ok()) << formatErrors(withSpin("100").errors);
  EXPECT_TRUE(hasError(withSpin("300"), "bodies[0].spin", "at or above the sound speed, 22.1"))
      << formatErrors(withSpin("300").errors);
  EXPECT_TRUE(hasError(withSpin("9223372036854775807"), "bodies[0].spin", "sound speed"));
  // A velocity over an explicit sound speed (the default follows the bodies'
  // velocities and stays above them).
  std::string j = kValid;
  j.replace(j.find("\"duration\": 1"), 13, "\"duration\": 1, \"sound_speed\": 5");
  j.replace(
      j.rfind('}'), 1,
      ", \"bodies\": [{\"shapes\": [" + box + "], \"density\": 1000, \"velocity\": {\"x\": 6}}]}");
  EXPECT_TRUE(hasError(fromJson(j), "bodies[0].velocity", "at or above the sound speed, 5 m/s"))
      << formatErrors(fromJson(j).errors);
  j.replace(j.find("\"x\": 6"), 6, "\"x\": 4");
  EXPECT_TRUE(fromJson(j).ok()) << formatErrors(fromJson(j).errors);
}

TEST(Scenario, InvalidRigidBodiesNameTheField) {
  const std::string circle = R"({"circle": {"center": {"x": 0.5, "z": 0.7}, "radius": 0.1}})";
  EXPECT_TRUE(hasError(withBody(R"({"shapes": [], "density": 1000})"), "bodies[0].shapes",
                       "needs a shape"));
  EXPECT_TRUE(hasError(withBody("{\"shapes\": [" + circle + "], \"density\": 0}"),
                       "bodies[0].density", "must be in (0"));
  EXPECT_TRUE(hasError(
      withBody(R"({"shapes": [{"circle": {"center": {"x": 0.5, "z": 0.7}, "radius": 0.01}}],
                                    "density": 1000})"),
      "bodies[0].shapes[0].circle.radius", "must be in [0.04"));
  EXPECT_TRUE(hasError(
      withBody(R"({"shapes": [{"circle": {"center": {"x": 0.95, "z": 0.7}, "radius": 0.1}}],
                                    "density": 1000})"),
      "bodies[0].shapes[0].circle", "inside the domain"));
  EXPECT_TRUE(
      hasError(withBody("{\"shapes\": [" + circle + ", " + circle + "], \"density\": 1000}"),
               "bodies[0].shapes", "exactly one"));
  EXPECT_TRUE(hasError(withBody(R"({"shapes": [{"polygon": {"vertices": [{"x": 0.3, "z": 0.6},
      {"x": 0.7, "z": 0.6}, {"x": 0.5, "z": 0.65}, {"x": 0.5, "z": 0.9}]}}], "density": 1000})"),
                       "bodies[0].shapes[0].polygon.vertices", "convex"));
  EXPECT_TRUE(hasError(withBody("{\"shapes\": [" + circle +
                                "], \"density\": 1000, \"spin\": 2, "
                                "\"fix_rotation\": true}"),
                       "bodies[0].spin", "fix_rotation"));
  EXPECT_TRUE(hasError(withBody("{\"shapes\": [" + circle +
                                "], \"density\": 1000, "
                                "\"axis\": {\"z\": 1}, \"velocity\": {\"x\": 1}}"),
                       "bodies[0].velocity", "along `axis`"));
  EXPECT_TRUE(
      hasError(withBody("{\"shapes\": [" + circle + "], \"density\": 1000, \"friction\": -1}"),
               "bodies[0].friction", "[0, 2]"));
  EXPECT_TRUE(hasError(withBody("{\"shapes\": [" + circle +
                                "], \"density\": 1000, "
                                "\"surface\": \"WALL_OPEN\"}"),
                       "bodies[0].surface", "WALL_FREE_SLIP or WALL_NO_SLIP"));
  // Not in the ground.
  {
    std::string j = kValid;
    j.replace(j.rfind('}'), 1,
              R"(, "terrain": [{"points": [{"x": 0.1, "z": 0.6}, {"x": 0.9, "z": 0.6}]}],
        "bodies": [{"density": 800, "shapes": [{"circle": {"center": {"x": 0.7, "z": 0.65}, "radius": 0.1}}]}]})");
    EXPECT_TRUE(hasError(fromJson(j), "bodies[0].shapes[0]", "in the ground"))
        << formatErrors(fromJson(j).errors);
    j.replace(j.find("\"z\": 0.65"), 9, "\"z\": 0.75");
    EXPECT_TRUE(fromJson(j).ok()) << formatErrors(fromJson(j).errors);
    // Set down on the line: up to 1e-3 dx (2e-5 m) in counts as touching it.
    j.replace(j.find("\"z\": 0.75"), 9, "\"z\": 0.69999");  // 1e-5 m in
    EXPECT_TRUE(fromJson(j).ok()) << formatErrors(fromJson(j).errors);
    j.replace(j.find("\"z\": 0.69999"), 12, "\"z\": 0.69997");  // 3e-5 m in
    EXPECT_TRUE(hasError(fromJson(j), "bodies[0].shapes[0]", "in the ground"))
        << formatErrors(fromJson(j).errors);
  }
  // A particle body counts towards the particle limit: the fluid's 625
  // particles pass a limit of 1000, with a 0.8 x 0.4 m body (800 more) they do not.
  {
    std::string j = kValid;
    j.replace(j.rfind('}'), 1, R"(, "bodies": [{"model": "BODY_PARTICLES", "density": 800,
        "shapes": [{"box": {"center": {"x": 0.5, "z": 0.75}, "width": 0.8, "height": 0.4}}]}]})");
    v1::Scenario msg;
    std::string error;
    ASSERT_TRUE(parseJson(j, msg, error)) << error;
    Limits limits;
    limits.max_particles = 1000;
    EXPECT_TRUE(hasError(translate(msg, limits), "numerics.dx", "particle bodies"));
    msg.mutable_bodies(0)->set_model(v1::BODY_BOUNDARY);
    EXPECT_TRUE(translate(msg, limits).ok());
  }
  // A union is fine for a particle body, and a concave polygon too.
  const Translation t = withBody(R"({"model": "BODY_PARTICLES", "density": 800, "shapes": [
      {"box": {"center": {"x": 0.5, "z": 0.7}, "width": 0.2, "height": 0.1, "angle": 0.3}},
      {"polygon": {"vertices": [{"x": 0.3, "z": 0.6}, {"x": 0.7, "z": 0.6}, {"x": 0.5, "z": 0.65},
                                {"x": 0.5, "z": 0.9}]}}]})");
  EXPECT_TRUE(t.ok()) << formatErrors(t.errors);
}

// A solitary wave on a rectangle 10 m x 1 m: the `wave` member of the
// fluid body's JSON (empty: none).
Translation withWave(const std::string& wave, const std::string& shape = "",
                     const std::string& extra = "") {
  const std::string body =
      shape.empty() ? R"("rectangle": {"lower": {"x": 0, "z": 0}, "upper": {"x": 10, "z": 1}})"
                    : shape;
  return fromJson(R"({
    "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 10, "z": 1.5}},
    "materials": [{"name": "water", "density": 1000}],
    "fluids": [{)" +
                  body + R"(, "solitary_wave": )" + wave + extra + R"(}],
    "numerics": {"dx": 0.05, "duration": 1}})");
}

TEST(Scenario, ASolitaryWaveShapesTheSurfaceAndSetsTheVelocities) {
  const Translation t = withWave(R"({"height": 0.2, "crest_x": 5})");
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  const SolitaryWave& w = t.spec.regions[0].wave;
  EXPECT_EQ(w.height, 0.2);
  EXPECT_EQ(w.depth, 1.0);
  EXPECT_EQ(w.crest_x, 5.0);
  EXPECT_EQ(w.direction, 1);
  // The polygon's top is the wave's surface: its area is the still water's
  // plus the wave's volume between the ends, 2 H tanh(5 k) / k, to the
  // trapezoid rule's error at dx / 4.
  const double k = std::sqrt(3.0 * 0.2 / 4.0), volume = 2.0 * 0.2 * std::tanh(5.0 * k) / k;
  EXPECT_NEAR(0.5 * std::abs(signedArea2(t.spec.regions[0].polygon)), 10.0 + volume, 1e-4);

  const BuiltCase b = buildCase(t.spec);
  const double g = 9.81, C = std::sqrt(g * 1.2), dx = 0.05;
  double excess = 0.0, momentum = 0.0, w_max = 0.0;
  std::size_t fluid = 0;
  for (std::size_t i = 0; i < b.particles.size(); ++i) {
    if (b.particles.kind[i] != 0) continue;
    ++fluid;
    const double x = b.particles.r[0][i], z = b.particles.r[1][i];
    const Vec v(b.particles.v[0][i], b.particles.v[1][i]);
    const double e = w.eta(x);
    // u = C eta / (d + eta), w = -z du/dx: each particle, to round-off.
    ASSERT_NEAR(v[0], C * e / (1.0 + e), 1e-12) << x;
    ASSERT_NEAR(v[1], -z * C / ((1.0 + e) * (1.0 + e)) * w.detadx(x), 1e-12) << x;
    momentum += v[0] * dx * dx;
    w_max = std::max(w_max, std::abs(v[1]));
    if (z > 1.0) excess += dx * dx;
  }
  // The water above the still level is the wave's volume to within the
  // lattice's quantisation of the surface (one row of cells along the
  // wave's length, dx x 2 / k ~ 0.12 m2: the volume 0.73 m2 within a sixth).
  EXPECT_NEAR(excess, volume, volume / 6) << fluid;
  // Depth-integrated u is C eta: the momentum per density is C 2 H / k,
  // within the same quantisation.
  EXPECT_NEAR(momentum, C * volume, C * volume / 6);
  EXPECT_GT(w_max, 0.0);

  const Translation back = withWave(R"({"height": 0.2, "crest_x": 5, "towards_negative": true})");
  ASSERT_TRUE(back.ok()) << formatErrors(back.errors);
  const BuiltCase bb = buildCase(back.spec);
  double m_back = 0.0;
  for (std::size_t i = 0; i < bb.particles.size(); ++i)
    if (bb.particles.kind[i] == 0) m_back += bb.particles.v[0][i] * dx * dx;
  EXPECT_NEAR(m_back, -momentum, 1e-9);
}

TEST(Scenario, InvalidSolitaryWavesNameTheField) {
  EXPECT_TRUE(hasError(withWave(R"({"height": 0, "crest_x": 5})"), "fluids[0].solitary_wave.height",
                       "must be in (0, 0.6]"));
  EXPECT_TRUE(hasError(withWave(R"({"height": 0.7, "crest_x": 5})"),
                       "fluids[0].solitary_wave.height", "must be in (0, 0.6]"));
  EXPECT_TRUE(hasError(withWave(R"({"height": 0.2, "crest_x": 11})"),
                       "fluids[0].solitary_wave.crest_x", "must be in [0, 10]"));
  EXPECT_TRUE(hasError(withWave(R"({"height": 0.6, "crest_x": 5})"),
                       "fluids[0].solitary_wave.height", "above the domain's top"));
  EXPECT_TRUE(hasError(
      withWave(
          R"({"height": 0.2, "crest_x": 5})",
          R"("polygon": {"vertices": [{"x": 0, "z": 0}, {"x": 4, "z": 0}, {"x": 4, "z": 1}]})"),
      "fluids[0].solitary_wave", "needs a rectangle"));
  EXPECT_TRUE(hasError(
      withWave(R"({"height": 0.2, "crest_x": 5})", "", R"(, "velocity": {"x": 1, "z": 0})"),
      "fluids[0].velocity", "must be zero with a solitary_wave"));
  const Translation sideways = fromJson(R"({
    "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 10, "z": 1.5}},
    "materials": [{"name": "water", "density": 1000}],
    "fluids": [{"rectangle": {"lower": {"x": 0, "z": 0}, "upper": {"x": 10, "z": 1}},
                "solitary_wave": {"height": 0.2, "crest_x": 5}}],
    "numerics": {"dx": 0.05, "duration": 1, "gravity": {"x": 1, "z": -9.81}}})");
  EXPECT_TRUE(hasError(sideways, "fluids[0].solitary_wave", "needs gravity along -z"))
      << formatErrors(sideways.errors);
}

TEST(Scenario, RejectsUnknownFieldsAndBadJson) {
  std::string j = kValid;
  j.replace(j.find("\"dx\""), 4, "\"dxx\"");
  EXPECT_TRUE(hasError(fromJson(j), "file", "dxx"));
  EXPECT_TRUE(hasError(fromJson("{not json"), "file"));
  const Translation t = loadCaseFile("/nonexistent/case.json");
  EXPECT_TRUE(hasError(t, "file", "cannot read"));
  // A directory opens as a stream that reads nothing: named as what it is,
  // not as "Unexpected end of string" (the message until 2026-12-25).
  const Translation d = loadCaseFile(testing::sourcePath("cases"));
  EXPECT_TRUE(hasError(d, "file", "is a directory, not a case file")) << formatErrors(d.errors);
}

TEST(Scenario, RejectsBadGeometry) {
  Translation t = fromJson(R"({
    "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 1, "z": 1}, "left": "WALL_PERIODIC"},
    "materials": [{"name": "water", "density": 1000}, {"name": "mud", "density": 1800}],
    "fluids": [{"polygon": {"vertices": [{"x": 0, "z": 0}, {"x": 0.5, "z": 0.5},
                                          {"x": 0.5, "z": 0}, {"x": 0, "z": 0.5}]}},
               {"material": "lava", "rectangle": {"lower": {"x": 0.2, "z": 0}, "upper": {"x": 2, "z": 0.5}}}],
    "terrain": [{"points": [{"x": 0, "z": 0}]}],
    "probes": {"gauges": [{"x": 5}]},
    "numerics": {"dx": 0.02, "duration": 1}
  })");
  EXPECT_TRUE(hasError(t, "domain.right", "WALL_PERIODIC")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "fluids[0].material", "several")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "fluids[0].polygon.vertices", "intersects")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "fluids[1].material", "lava")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "fluids[1].rectangle", "inside the domain")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "terrain[0].points", "at least 2")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "probes.gauges[0].x", "[0, 1]")) << formatErrors(t.errors);
}

// A non-finite point is refused as such, naming it ("NaN" and "Infinity"
// are numbers in proto3 JSON); a run-up's still-water level lies in the
// domain; an axis is a direction, of any length a double holds.
TEST(Scenario, NonFinitePointsAndLevelsAreNamed) {
  Translation t = fromJson(R"({
    "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 1, "z": 1}},
    "materials": [{"name": "water", "density": 1000}],
    "fluids": [{"polygon": {"vertices": [{"x": 0, "z": 0}, {"x": 0.5, "z": "NaN"},
                                          {"x": 0, "z": 0.5}]}}],
    "terrain": [{"points": [{"x": 0.5, "z": "NaN"}, {"x": 0.9, "z": 0.1}]}],
    "probes": {"runup": [{"line": [{"x": "Infinity", "z": 0}, {"x": 0.9, "z": 0.9}],
                          "still_water_level": -1e308}]},
    "numerics": {"dx": 0.02, "duration": 1}
  })");
  EXPECT_TRUE(hasError(t, "fluids[0].polygon.vertices[1]", "must be finite"))
      << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "terrain[0].points[0]", "must be finite")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "probes.runup[0].line[0]", "must be finite")) << formatErrors(t.errors);
  EXPECT_TRUE(hasError(t, "probes.runup[0].still_water_level", "must be in [0, 1]"))
      << formatErrors(t.errors);

  // Under a gravity tilted by 30 degrees (up = (0.5, 0.866)) the domain's
  // corners lie at elevations 0 to 1.366: 1.2 is a level in it, 1.4 is not.
  for (const auto& [level, ok] : {std::pair<double, bool>{1.2, true}, {1.4, false}}) {
    const Translation tilted = fromJson(R"({
      "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 1, "z": 1}},
      "materials": [{"name": "water", "density": 1000}],
      "fluids": [{"rectangle": {"lower": {"x": 0, "z": 0}, "upper": {"x": 0.5, "z": 0.5}}}],
      "probes": {"runup": [{"line": [{"x": 0.6, "z": 0}, {"x": 0.9, "z": 0.9}],
                            "still_water_level": )" +
                                        std::to_string(level) + R"(}]},
      "numerics": {"dx": 0.02, "duration": 1, "gravity": {"x": -4.905, "z": -8.49571}}
    })");
    EXPECT_EQ(tilted.ok(), ok) << level << ": " << formatErrors(tilted.errors);
    if (!ok) {
      EXPECT_TRUE(hasError(tilted, "probes.runup[0].still_water_level", "must be in [0, 1.366"))
          << formatErrors(tilted.errors);
    }
  }

  for (const auto& [axis, want] :
       std::vector<std::pair<std::string, Vec>>{{R"({"x": -1e308, "z": 1})", Vec(-1.0, 1e-308)},
                                                {R"({"z": 1e-200})", Vec(0.0, 1.0)},
                                                {R"({"x": 3, "z": 4})", Vec(0.75, 1.0)}}) {
    const Translation b = withBody(
        R"({"shapes": [{"circle": {"center": {"x": 0.5, "z": 0.7}, "radius": 0.1}}],
            "density": 2700, "axis": )" +
        axis + "}");
    ASSERT_TRUE(b.ok()) << axis << ": " << formatErrors(b.errors);
    EXPECT_EQ(b.spec.bodies[0].axis, want) << axis;
  }
}

TEST(Scenario, RejectsRunsBeyondTheParticleLimit) {
  std::string j = kValid;
  j.replace(j.find("\"dx\": 0.02"), 10, "\"dx\": 0.00001");
  const Translation t = fromJson(j);
  EXPECT_TRUE(hasError(t, "numerics.dx", "limit")) << formatErrors(t.errors);
}

// Terrain wall particles count too: a zigzag of 10,000 points across a
// 100 m domain is 980 km of wall, 2.9e7 wall particles at dx = 0.1 m in 3
// layers, for 2,500 fluid particles. It used to pass validation (after 25 s
// of clearance checks) and then fill the memory.
TEST(Scenario, RefusesTerrainWithMoreWallParticlesThanTheLimit) {
  std::string pts;
  for (int k = 0; k < 10000; ++k)
    pts += std::string(k ? ", " : "") + "{\"x\": " + (k % 2 ? "99" : "1") +
           ", \"z\": " + std::to_string(10.0 + 80.0 * k / 10000) + "}";
  const std::string j = R"({
    "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 100, "z": 100},
               "left": "WALL_FREE_SLIP", "right": "WALL_FREE_SLIP", "bottom": "WALL_FREE_SLIP"},
    "materials": [{"name": "water", "density": 1000}],
    "fluids": [{"rectangle": {"lower": {"x": 0, "z": 0}, "upper": {"x": 5, "z": 5}}}],
    "terrain": [{"points": [)" +
                        pts + R"(]}],
    "numerics": {"dx": 0.1, "duration": 0.01}})";
  const Translation t = fromJson(j);
  EXPECT_TRUE(hasError(t, "terrain[0].points", "wall particles")) << formatErrors(t.errors);
}

// Terrain and a site's ground get enough rows of wall particles for the
// kernel's support 2h unless they say: 3 at h = 1.5 dx, 4 at 2 dx, 6 at 3 dx.
TEST(Scenario, WallLayersCoverTheKernelsSupport) {
  const auto layers = [](const std::string& numerics, const std::string& terrain_extra) {
    const Translation t = fromJson(R"({
      "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 2, "z": 2}},
      "materials": [{"name": "water", "density": 1000}],
      "fluids": [{"rectangle": {"lower": {"x": 0.5, "z": 0.5}, "upper": {"x": 1, "z": 1}}}],
      "terrain": [{"points": [{"x": 0.4, "z": 0.4}, {"x": 1.6, "z": 0.4}])" +
                                   terrain_extra + R"(}],
      "numerics": {"dx": 0.05, "duration": 0.1)" +
                                   numerics + "}}");
    EXPECT_TRUE(t.ok()) << formatErrors(t.errors);
    return t.ok() ? t.spec.terrain[0].layers : -1;
  };
  EXPECT_EQ(layers("", ""), 3);
  EXPECT_EQ(layers(R"(, "h_over_dx": 1.2)", ""), 3);
  EXPECT_EQ(layers(R"(, "h_over_dx": 2)", ""), 4);
  EXPECT_EQ(layers(R"(, "h_over_dx": 2.2)", ""), 5);
  EXPECT_EQ(layers(R"(, "h_over_dx": 3)", ""), 6);
  EXPECT_EQ(layers(R"(, "h_over_dx": 2)", R"(, "layers": 2)"), 2);  // as asked

  Case flume = testing::loadCase("cases/impulse-flume.json");  // a site, h = 1.5 dx
  EXPECT_EQ(flume.terrain[0].layers, 3);
}

// The rule's reason: water at rest in a terrain container at h = 3 dx. With
// the old default of 3 rows (the support is 6 dx) the water leaked through
// the ground within a second (measured at 2 s: 82 of 1,250 particles out,
// particles 0.15 m below the floor at 4.7 m/s); with 6 rows it stays at rest
// (0.03 m/s, hydrostatic pressure within 0.4 % median).
TEST(Scenario, WaterStaysInATerrainContainerWithAWideKernel) {
  const auto run = [](const std::string& layers) {
    const Translation t = fromJson(R"({
      "domain": {"lower": {"x": -0.3, "z": -0.3}, "upper": {"x": 1.3, "z": 1.0},
                 "left": "WALL_OPEN", "right": "WALL_OPEN", "bottom": "WALL_OPEN", "top": "WALL_OPEN"},
      "materials": [{"name": "water", "density": 1000}],
      "fluids": [{"rectangle": {"lower": {"x": 0, "z": 0}, "upper": {"x": 1, "z": 0.5}}}],
      "terrain": [{"points": [{"x": 0, "z": 0.8}, {"x": 0, "z": 0}, {"x": 1, "z": 0},
                              {"x": 1, "z": 0.8}])" +
                                   layers + R"(}],
      "numerics": {"dx": 0.02, "duration": 1, "h_over_dx": 3}})");
    EXPECT_TRUE(t.ok()) << formatErrors(t.errors);
    Simulation sim(t.spec);
    testing::SampleRecord rec;
    const RunSummary sum = sim.run(rec);
    double lowest = 1e9, fastest = 0.0;
    const ParticleSet& ps = sim.particles();
    for (std::size_t i = 0; i < ps.size(); ++i) {
      if (ps.kind[i] != 0) continue;
      lowest = std::min(lowest, ps.r[1][i]);
      fastest = std::max(fastest, std::hypot(ps.v[0][i], ps.v[1][i]));
    }
    return std::make_tuple(sum.removed, lowest, fastest);
  };
  const auto [removed, lowest, fastest] = run("");
  EXPECT_EQ(removed, 0);
  EXPECT_GT(lowest, 0.0);   // no particle below the floor line (the first row sits at dx/2)
  EXPECT_LT(fastest, 0.1);  // at rest: 0.03 m/s measured at 2 s
  const auto [removed3, lowest3, fastest3] = run(R"(, "layers": 3)");
  EXPECT_TRUE(removed3 > 0 || lowest3 < 0.0 || fastest3 > 0.1)  // the old default leaks
      << removed3 << " " << lowest3 << " " << fastest3;
}

// A rectangle of water drawn across a terrain line (the simple way to write
// a channel ending on a 1:3 beach) is clipped to the line's open side: every
// lattice point of the rectangle in front of the line is water, none behind
// it at any depth. Before, only the band of wall particles was cleared and
// 3,151 lattice points deeper under the beach stayed water, under the wall.
TEST(Scenario, AFluidBodyAcrossATerrainLineIsClippedToItsOpenSide) {
  const Translation t = fromJson(R"({
    "domain": {"lower": {"x": -0.5, "z": -0.5}, "upper": {"x": 9.5, "z": 2.5},
               "left": "WALL_OPEN", "right": "WALL_OPEN", "bottom": "WALL_OPEN", "top": "WALL_OPEN"},
    "materials": [{"name": "water", "density": 1000}],
    "fluids": [{"rectangle": {"lower": {"x": 0, "z": 0}, "upper": {"x": 6, "z": 1}}}],
    "terrain": [{"points": [{"x": 0, "z": 2}, {"x": 0, "z": 0}, {"x": 3, "z": 0}, {"x": 9, "z": 2}]}],
    "numerics": {"dx": 0.02, "duration": 1}})");
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  const std::vector<Vec>& line = t.spec.terrain.at(0).points;
  const double dx = 0.02;
  // The lattice points (cell centres from the domain's lower corner) of the
  // rectangle on the open side of the line, by brute force.
  long expected = 0, behind = 0;
  for (long k = 0; - 0.5 + (k + 0.5) * dx < 2.5; ++k)
    for (long i = 0; - 0.5 + (i + 0.5) * dx < 9.5; ++i) {
      const Vec p(-0.5 + (i + 0.5) * dx, -0.5 + (k + 0.5) * dx);
      if (p[0] <= 0 || p[0] >= 6 || p[1] <= 0 || p[1] >= 1) continue;
      const LineSide side = sideOfLine(p, line);
      if (side.within && side.signed_distance <= 0.0)
        behind += side.signed_distance < -4.0 * dx;  // deeper than the wall band
      else
        ++expected;
    }
  EXPECT_EQ(behind, 3151);
  const BuiltCase built = buildCase(t.spec);
  const ParticleSet& ps = built.particles;
  long fluid = 0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
    ++fluid;
    const LineSide side = sideOfLine(Vec(ps.r[0][i], ps.r[kVertical][i]), line);
    ASSERT_TRUE(side.signed_distance > 0.0 || !side.within)
        << "water in the ground at " << ps.r[0][i] << ", " << ps.r[kVertical][i];
  }
  EXPECT_EQ(fluid, expected);
  // The water's area: the rectangle less the beach's triangle under it
  // (6 x 1 - 3 x 1 / 2), within half a spacing along the wet line.
  EXPECT_NEAR(static_cast<double>(fluid) * dx * dx, 4.5, 0.5 * dx * (3.0 + std::hypot(3.0, 1.0)));
}

const FieldError* findError(const Translation& t, const std::string& field) {
  for (const FieldError& e : t.errors)
    if (e.field == field) return &e;
  return nullptr;
}

std::string replaced(std::string j, const std::string& from, const std::string& to) {
  const auto at = j.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) j.replace(at, from.size(), to);
  return j;
}

// A viscosity typed in mPa s as Pa s makes eq. (10)'s viscous limit hold dt
// at 1e-10 s: the scenario is refused as over the step limit, naming the field.
// The implicit viscous update needs a viscous term to solve, and is not
// available with bodies: both refused naming numerics.implicit_viscosity.
TEST(Scenario, ImplicitViscosityNamesWhatItCannotGoWith) {
  const std::string on =
      replaced(kValid, R"("duration": 1)", R"("duration": 1, "implicit_viscosity": true)");
  EXPECT_TRUE(fromJson(on).ok());
  EXPECT_TRUE(hasError(
      fromJson(replaced(on, R"("duration": 1)", R"("duration": 1, "laminar_viscosity": false)")),
      "numerics.implicit_viscosity", "needs numerics.laminar_viscosity"));
  std::string j = on;
  j.replace(
      j.rfind('}'), 1,
      R"(, "bodies": [{"shapes": [{"circle": {"center": {"x": 0.5, "z": 0.7}, "radius": 0.1}}],
                "density": 1000}]})");
  EXPECT_TRUE(hasError(fromJson(j), "numerics.implicit_viscosity", "not available with bodies"))
      << formatErrors(fromJson(j).errors);
}

// numerics.implicit_viscosity: unset, the implicit update where it pays
// (kAuto), except where it cannot run (bodies, no laminar term); true, every
// step; false, never.
TEST(Scenario, TheViscousUpdateIsAutomaticUnlessTold) {
  auto mode = [](const std::string& json) {
    const Translation t = fromJson(json);
    EXPECT_TRUE(t.ok()) << formatErrors(t.errors);
    return t.spec.numerics.viscous_update;
  };
  EXPECT_EQ(mode(kValid), ViscousUpdate::kAuto);
  EXPECT_EQ(
      mode(replaced(kValid, R"("duration": 1)", R"("duration": 1, "implicit_viscosity": true)")),
      ViscousUpdate::kImplicit);
  EXPECT_EQ(
      mode(replaced(kValid, R"("duration": 1)", R"("duration": 1, "implicit_viscosity": false)")),
      ViscousUpdate::kExplicit);
  EXPECT_EQ(
      mode(replaced(kValid, R"("duration": 1)", R"("duration": 1, "laminar_viscosity": false)")),
      ViscousUpdate::kExplicit);
  std::string j = kValid;
  j.replace(
      j.rfind('}'), 1,
      R"(, "bodies": [{"shapes": [{"circle": {"center": {"x": 0.5, "z": 0.7}, "radius": 0.1}}],
                "density": 1000}]})");
  EXPECT_EQ(mode(j), ViscousUpdate::kExplicit);
}

// The translated numerics of kValid with `extra` added to its numerics.
Numerics numericsWith(const std::string& extra) {
  const Translation t = fromJson(
      extra.empty() ? kValid : replaced(kValid, R"("duration": 1)", R"("duration": 1, )" + extra));
  EXPECT_TRUE(t.ok()) << formatErrors(t.errors);
  return t.spec.numerics;
}

// numerics.stretch_below_pressure_floor: unset, on (the default since
// 2026-12-22, docs/physics.md "Volume: the density a stretch leaves"); false,
// the density clip at the pressure floor's density; true, on.
TEST(Scenario, TheBulkRecordsAStretchBelowThePressureFloorUnlessTold) {
  EXPECT_TRUE(numericsWith("").stretch_below_pressure_floor);
  EXPECT_FALSE(
      numericsWith(R"("stretch_below_pressure_floor": false)").stretch_below_pressure_floor);
  EXPECT_TRUE(numericsWith(R"("stretch_below_pressure_floor": true)").stretch_below_pressure_floor);
}

// numerics.lone_particles_take_ambient_pressure: unset, on (the default since
// 2026-12-23, docs/physics.md "Heavy particles at a free surface"); false,
// the pressure the particle's density records; true, on.
TEST(Scenario, LoneParticlesTakeTheAmbientPressureUnlessTold) {
  EXPECT_TRUE(numericsWith("").lone_particles_take_ambient_pressure);
  EXPECT_FALSE(numericsWith(R"("lone_particles_take_ambient_pressure": false)")
                   .lone_particles_take_ambient_pressure);
  EXPECT_TRUE(numericsWith(R"("lone_particles_take_ambient_pressure": true)")
                  .lone_particles_take_ambient_pressure);
}

// The numerics as a run uses them: what pinDefaults must not change.
std::string numericsOf(const Numerics& n) {
  std::ostringstream os;
  os.precision(17);
  os << n.dx << ' ' << n.h_over_dx << ' ' << static_cast<int>(n.kernel) << ' ' << n.sound_speed
     << ' ' << n.sound_speed_factor << ' ' << n.alpha << ' ' << n.force_coefficient << ' '
     << static_cast<int>(n.diffusion) << ' ' << n.delta << ' ' << n.artificial_viscosity << ' '
     << n.laminar_viscosity << n.spray_at_ambient_pressure << n.stretch_below_pressure_floor
     << n.lone_particles_take_ambient_pressure << ' ' << static_cast<int>(n.viscous_update) << ' '
     << n.t_end << ' ' << n.max_steps << ' ' << n.gravity[0] + 0.0 << ' ' << n.gravity[1] << ' '
     << n.body_force.transpose() << ' ' << n.max_lost_fraction;
  return os.str();
}

// pinDefaults writes out every numerics option a scenario may leave out
// (fields declared optional, enums left UNSPECIFIED; implicit_viscosity's absence
// is a choice of its own) and changes nothing a run does: for kValid and every
// case in cases/, the same Case numerics and the same particles.
TEST(Scenario, PinnedDefaultsWriteOutEveryOptionAndChangeNothing) {
  std::vector<std::string> texts{kValid};
  for (const auto& e : std::filesystem::directory_iterator(testing::sourcePath("cases"))) {
    if (e.path().extension() != ".json") continue;
    std::ifstream in(e.path());
    texts.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  ASSERT_GE(texts.size(), 10u);
  const auto* desc = v1::Numerics::descriptor();
  const auto* refl = v1::Numerics::GetReflection();
  for (const std::string& text : texts) {
    v1::Scenario s;
    std::string error;
    ASSERT_TRUE(parseJson(text, s, error)) << error;
    v1::Scenario pinned = s;
    pinDefaults(pinned);
    for (int k = 0; k < desc->field_count(); ++k) {
      const auto* f = desc->field(k);
      if (f->name() == "implicit_viscosity") continue;
      if (f->has_optional_keyword()) {
        EXPECT_TRUE(refl->HasField(pinned.numerics(), f)) << f->name() << " is left out";
      } else if (f->type() == google::protobuf::FieldDescriptor::TYPE_ENUM) {
        EXPECT_NE(refl->GetEnumValue(pinned.numerics(), f), 0) << f->name() << " is UNSPECIFIED";
      }
    }
    EXPECT_EQ(pinned.numerics().has_implicit_viscosity(), s.numerics().has_implicit_viscosity());
    const Translation a = translate(s), b = translate(pinned);
    ASSERT_TRUE(a.ok() && b.ok()) << s.name();
    EXPECT_EQ(numericsOf(a.spec.numerics), numericsOf(b.spec.numerics)) << s.name();
    EXPECT_EQ(a.spec.regions.size(), b.spec.regions.size()) << s.name();
    // Pinned twice is pinned once; the record reads back the same.
    v1::Scenario again = pinned, back;
    pinDefaults(again);
    EXPECT_EQ(again.SerializeAsString(), pinned.SerializeAsString());
    ASSERT_TRUE(parseJson(toJson(pinned), back, error)) << error;
    EXPECT_EQ(back.SerializeAsString(), pinned.SerializeAsString()) << s.name();
  }
}

// A continuation (--resume, --extend, continue_job) runs with the options its
// run started with where the case leaves them out, not with the defaults of
// the build that continues it; an option the case sets otherwise is a
// difference. `stored` stands for a record of a build whose defaults were
// others (lone particles off, alpha 0.3).
TEST(Scenario, AContinuationKeepsTheOptionsItsRunStartedWith) {
  const std::string stored =
      replaced(kValid, R"("duration": 1)",
               R"("duration": 1, "alpha": 0.3, "lone_particles_take_ambient_pressure": false)");
  const std::string longer = replaced(kValid, R"("duration": 1)", R"("duration": 2)");
  EXPECT_EQ(extensionDifference(stored, longer), "");
  EXPECT_EQ(scenarioDifference(stored, kValid), "");
  v1::Scenario st, now;
  std::string error;
  ASSERT_TRUE(parseJson(stored, st, error) && parseJson(longer, now, error)) << error;
  const v1::Scenario run = continuationOf(st, now);
  EXPECT_EQ(run.numerics().alpha(), 0.3);
  EXPECT_TRUE(run.numerics().has_lone_particles_take_ambient_pressure());
  EXPECT_FALSE(run.numerics().lone_particles_take_ambient_pressure());
  EXPECT_EQ(run.numerics().duration(), 2.0);
  EXPECT_EQ(run.numerics().h_over_dx(), 1.5);  // left out by both: this build's default
  const Translation t = translate(run);
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  EXPECT_FALSE(t.spec.numerics.lone_particles_take_ambient_pressure);
  EXPECT_EQ(t.spec.numerics.alpha, 0.3);
  // Set otherwise in the case: named.
  const std::string other = replaced(
      kValid, R"("duration": 1)", R"("duration": 2, "lone_particles_take_ambient_pressure": true)");
  const std::string d = extensionDifference(stored, other);
  EXPECT_NE(d.find("lone_particles_take_ambient_pressure"), std::string::npos) << d;
  EXPECT_EQ(d.find("alpha"), std::string::npos) << d;
  // What is not an option is not carried over: a body force left out is none.
  const std::string forced =
      replaced(kValid, R"("duration": 1)", R"("duration": 1, "body_force": {"x": 1})");
  EXPECT_NE(extensionDifference(forced, longer).find("body_force"), std::string::npos);
  // A record that left its options out (before pinDefaults) and a pinned case
  // of the same scenario are the same.
  v1::Scenario pinned;
  ASSERT_TRUE(parseJson(kValid, pinned, error)) << error;
  pinDefaults(pinned);
  EXPECT_EQ(scenarioDifference(kValid, toJson(pinned)), "");
  EXPECT_EQ(scenarioDifference(toJson(pinned), kValid), "");
}

TEST(Scenario, RefusesRunsThatNeedMoreStepsThanTheLimit) {
  // nu = 1e6 m2/s, h = 0.03 m: dt = 0.2 h^2 / (2 nu) = 9e-11 s, 1.1e10 steps for 1 s.
  const std::string sticky =
      replaced(kValid, R"("density": 1000})", R"("density": 1000, "viscosity": 1e9})");
  Translation t = fromJson(sticky);
  const FieldError* e = findError(t, "materials[0].viscosity");
  ASSERT_NE(e, nullptr) << formatErrors(t.errors);
  EXPECT_TRUE(e->limit);
  EXPECT_NE(e->message.find("viscous limit"), std::string::npos) << e->message;
  EXPECT_NE(e->message.find("the limit is 1e+08 steps"), std::string::npos) << e->message;
  // By default (the implicit update chosen automatically) the message says
  // how to run it if the viscosity is meant; explicit, it does not.
  EXPECT_NE(e->message.find("numerics.implicit_viscosity true"), std::string::npos) << e->message;
  EXPECT_EQ(t.errors.size(), 1u) << formatErrors(t.errors);
  const Translation off = fromJson(
      replaced(sticky, R"("duration": 1)", R"("duration": 1, "implicit_viscosity": false)"));
  ASSERT_NE(findError(off, "materials[0].viscosity"), nullptr) << formatErrors(off.errors);
  EXPECT_EQ(findError(off, "materials[0].viscosity")->message.find("implicit_viscosity"),
            std::string::npos);
  // A run capped by numerics.max_steps stays within the limit, and a job the
  // server accepted earlier under other limits is translated as it is.
  EXPECT_TRUE(
      fromJson(replaced(sticky, R"("duration": 1)", R"("duration": 1, "max_steps": 1000)")).ok());
  v1::Scenario msg;
  std::string error;
  ASSERT_TRUE(parseJson(sticky, msg, error)) << error;
  const Translation accepted = translate(msg, Limits::unlimited());
  ASSERT_TRUE(accepted.ok()) << formatErrors(accepted.errors);
  const StepBound b = stepBound(accepted.spec);
  EXPECT_NEAR(b.dt_viscous, 0.2 * 0.03 * 0.03 / (2.0 * 1e9 / 1000.0), 1e-24);
  EXPECT_EQ(b.viscous_material, 0);
  // Automatic: implicit at rest, so dt is the Courant limit's; explicit: the
  // viscous limit's.
  EXPECT_TRUE(b.implicit_at_rest);
  EXPECT_FALSE(b.viscous());
  EXPECT_EQ(b.dt(), b.dt_courant);
  Case expl = accepted.spec;
  expl.numerics.viscous_update = ViscousUpdate::kExplicit;
  EXPECT_TRUE(stepBound(expl).viscous());
  EXPECT_EQ(stepBound(expl).dt(), b.dt_viscous);

  // A Bingham material's consistency is the floor of its effective viscosity
  // (eq. 6 with n = 1): K = 1e7 Pa s over 2000 kg/m3, dt 1.8e-8 s, 5.5e8 steps
  // for 10 s.
  std::string slide =
      replaced(replaced(kValid, R"("materials": [{"name": "water", "density": 1000}])",
                        R"("materials": [{"name": "water", "density": 1000},
                       {"name": "mud", "density": 2000, "rheology": {"model":
                        "RHEOLOGY_HERSCHEL_BULKLEY", "yield_stress": 100, "consistency": 1e7}}])"),
               R"("fluids": [{)",
               R"("fluids": [{"material": "mud", "rectangle": {"lower": {"x": 0.6, "z": 0},
                            "upper": {"x": 0.9, "z": 0.3}}}, {"material": "water", )");
  slide = replaced(slide, R"("duration": 1)", R"("duration": 10)");
  t = fromJson(slide);
  EXPECT_TRUE(hasError(t, "materials[1].rheology.consistency", "viscous limit"))
      << formatErrors(t.errors);
  // With flow index 0.5 the effective viscosity has no floor: no bound, accepted.
  EXPECT_TRUE(fromJson(replaced(slide, R"("consistency": 1e7})",
                                R"("consistency": 1e7, "flow_index": 0.5})"))
                  .ok());

  // With the implicit viscous update the viscous limit does not apply: accepted.
  t = fromJson(
      replaced(sticky, R"("duration": 1)", R"("duration": 1, "implicit_viscosity": true)"));
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  EXPECT_EQ(t.spec.numerics.viscous_update, ViscousUpdate::kImplicit);
  EXPECT_FALSE(stepBound(t.spec).viscous());

  // The Courant limit: dt = 0.2 h / c with c = 1e5 m/s gives 6e-8 s.
  t = fromJson(replaced(kValid, R"("duration": 1)", R"("duration": 10, "sound_speed": 1e5)"));
  EXPECT_TRUE(hasError(t, "numerics.duration", "Courant limit")) << formatErrors(t.errors);
}

// The estimate is a lower bound of the steps a run takes, and a close one for
// fluid near rest: dt = alpha h / (c + |v|max) with |v| well below c = 10 sqrt(g H).
TEST(Scenario, EstimatedStepsBoundTheRunsStepsFromBelow) {
  const Translation t = fromJson(replaced(kValid, R"("duration": 1)", R"("duration": 0.05)"));
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  const std::int64_t estimate = estimatedSteps(t.spec);
  Simulation sim(t.spec);
  Observer none;
  const RunSummary sum = sim.run(none);
  EXPECT_GE(sum.steps, estimate);
  EXPECT_LE(static_cast<double>(sum.steps), 1.1 * static_cast<double>(estimate));
}

// A reservoir site: the Pontesei cross-section with a slide layer.
std::string site(const std::string& ground, double level, const std::string& layer) {
  return R"({
  "materials": [{"name": "water", "density": 1000},
                {"name": "slide", "density": 2000,
                 "rheology": {"model": "RHEOLOGY_HERSCHEL_BULKLEY", "yield_stress": 1500, "consistency": 1000}}],
  "site": {"ground": )" +
         ground + R"(, "water_level": )" + std::to_string(level) + R"(,
           "banks": [{"name": "left", "first_point": 0, "last_point": 1}]},
  "landslides": [{"material": "slide", "layer": )" +
         layer + R"(}],
  "probes": {"runup": [{"bank": "left"}]},
  "numerics": {"dx": 2, "duration": 1}
})";
}
const char* kGround =
    R"([{"x": 0, "z": 900}, {"x": 300, "z": 730}, {"x": 340, "z": 730}, {"x": 560, "z": 880}])";
const char* kLayer =
    R"({"bank": "left", "z_bottom": 790, "z_top": 890, "volume": 3e6, "width": 500})";

TEST(Site, SlopeLayerMatchesTheRequestedAreaWithinOnePercent) {
  const Translation t = fromJson(site(kGround, 787, kLayer));
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  const Case& c = t.spec;
  ASSERT_EQ(c.regions.size(), 2u);  // the slide, then the water
  EXPECT_EQ(c.regions[0].material, 1);
  EXPECT_EQ(c.regions[1].material, 0);
  ASSERT_EQ(c.terrain.size(), 1u);
  const BuiltCase b = buildCase(c);
  double slide = 0.0, water = 0.0;
  for (std::size_t i = 0; i < b.particles.size(); ++i) {
    if (b.particles.kind[i] != 0) continue;
    const double v = c.numerics.dx * c.numerics.dx;  // each particle is one lattice cell
    (b.particles.material[i] == 1 ? slide : water) += v;
  }
  // 6,000 m2 = 3e6 m3 / 500 m; the builder fits the layer thickness to the
  // nearest particle (4 m2 of 6,000).
  EXPECT_NEAR(slide, 6000.0, 60.0);
  // The water: the valley below 787 m, 7,524 m2 (the slide starts above the
  // level); the lattice row at the level is exact, the banks are staircases.
  EXPECT_NEAR(water, 7524.0, 0.05 * 7524.0);
  // Run-up: the site's water, from the site's level.
  ASSERT_EQ(c.probes.runup.size(), 1u);
  EXPECT_EQ(c.probes.runup[0].material, 0);
  EXPECT_EQ(c.probes.runup[0].still_water_level, 787.0);
  EXPECT_EQ(c.probes.front_material, 1);
  EXPECT_FALSE(c.probes.front_negative);  // the left bank falls towards +x
  // The derived domain is open on every side.
  for (WallKind w : c.domain.walls) EXPECT_EQ(w, WallKind::kOpen);
}

// A surveyed bank need be a slope only between the layer's elevations: a
// bump above z_top (the crest's rocks) and a flat bench below z_bottom (a
// road) are taken, and the layer still has the requested area. Until
// 2026-12-23 (third session) the whole bank had to rise or fall
// monotonically and the first case was refused ("between points 1 and 2");
// until 2026-12-24 a dip within the band was refused as well (now a rough
// stretch, ALayerOnANoisySurveyIsTheSmoothBanksLayer).
TEST(Site, ALayerLiesOnTheBankBetweenItsElevationsOnly) {
  auto withBank = [](const std::string& ground, int last) {
    std::string j = site(ground, 787, kLayer);
    const std::string from = R"("last_point": 1)";
    j.replace(j.find(from), from.size(), R"("last_point": )" + std::to_string(last));
    return j;
  };
  const char* rough =
      R"([{"x": 0, "z": 900}, {"x": 15, "z": 892}, {"x": 25, "z": 894}, {"x": 100, "z": 850},
          {"x": 200, "z": 785}, {"x": 230, "z": 785}, {"x": 300, "z": 730}, {"x": 340, "z": 730},
          {"x": 560, "z": 880}])";
  const Translation t = fromJson(withBank(rough, 6));
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  const BuiltCase b = buildCase(t.spec);
  double slide = 0.0, lowest = 1e9, highest = -1e9;
  for (std::size_t i = 0; i < b.particles.size(); ++i) {
    if (b.particles.kind[i] != 0 || b.particles.material[i] != 1) continue;
    slide += t.spec.numerics.dx * t.spec.numerics.dx;
    lowest = std::min(lowest, b.particles.r[kVertical][i]);
    highest = std::max(highest, b.particles.r[kVertical][i]);
  }
  EXPECT_NEAR(slide, 6000.0, 60.0);  // 1 %, as on the straight bank
  // The layer lies on the stretch between 790 and 890 m (x = 16.3 to 198.5 m):
  // its lowest particle within a spacing above 790 m, none above the top of
  // the layer's thickness over 890 m.
  EXPECT_GT(lowest, 790.0 - 2.0);
  EXPECT_LT(lowest, 790.0 + 2.0 * 2.0);
  EXPECT_LT(highest, 890.0 + 6000.0 / 180.0 + 2.0);
  EXPECT_FALSE(t.spec.probes.front_negative);
  // A dip of 5 m between 790 and 890 m: the layer lies over it, at its area.
  const char* dip =
      R"([{"x": 0, "z": 900}, {"x": 100, "z": 840}, {"x": 120, "z": 845}, {"x": 300, "z": 730},
          {"x": 340, "z": 730}, {"x": 560, "z": 880}])";
  const Translation d = fromJson(withBank(dip, 3));
  ASSERT_TRUE(d.ok()) << formatErrors(d.errors);
  const BuiltCase bd = buildCase(d.spec);
  double over_dip = 0.0;
  for (std::size_t i = 0; i < bd.particles.size(); ++i)
    if (bd.particles.kind[i] == 0 && bd.particles.material[i] == 1) over_dip += 4.0;
  EXPECT_NEAR(over_dip, 6000.0, 60.0);
  // A bank whose ends are level is no slope.
  const char* level =
      R"([{"x": 0, "z": 900}, {"x": 100, "z": 800}, {"x": 200, "z": 900}, {"x": 300, "z": 730},
          {"x": 340, "z": 730}, {"x": 560, "z": 880}])";
  EXPECT_TRUE(hasError(fromJson(withBank(level, 2)), "landslides[0].layer", "not a slope"));
}

// A surveyed bank is rough: the Pontesei slide bank as 601 points 0.5 m
// apart with +-0.4 m of noise (up and down within the band at every few
// points; refused until 2026-12-24, "the bank must rise or fall
// monotonically"). Its layer is the points within the fitted thickness of
// the ground (reservoir.hpp): the same area within 1 %, and the same slide
// as on the smooth bank: centroid within a quarter spacing, as thick within
// half a spacing (measured: 0.1 m and 0.12 m off). The same points sorted to
// fall monotonically were taken before, with a mitred layer that zigzagged
// and crossed itself: 1.5 m off in the centroid, 1.9 m too thick (the fill
// left holes under the crossings); they get the rough layer now (0.05 m, 0.18 m).
TEST(Site, ALayerOnANoisySurveyIsTheSmoothBanksLayer) {
  std::uint64_t state = 88172645463325252ull;  // xorshift: the same noise everywhere
  auto noise = [&]() {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return 0.4 * (2.0 * static_cast<double>(state >> 11) / 9007199254740992.0 - 1.0);
  };
  std::vector<double> z(601);
  for (int k = 0; k <= 600; ++k)
    z[k] = 900.0 - 170.0 * 0.5 * k / 300.0 + (k == 0 || k == 600 ? 0.0 : noise());
  // The same points sorted to fall all the way: jagged but monotonic, whose
  // mitred layer would zigzag and cross itself; it gets the rough layer too.
  std::vector<double> sorted = z;
  std::sort(sorted.begin(), sorted.end(), std::greater<double>());
  auto survey = [](const std::vector<double>& zs) {
    std::ostringstream ground;
    ground << "[";
    for (std::size_t k = 0; k < zs.size(); ++k)
      ground << "{\"x\": " << 0.5 * k << ", \"z\": " << zs[k] << "}, ";
    ground << R"({"x": 340, "z": 730}, {"x": 560, "z": 880}])";
    std::string j = site(ground.str(), 787, kLayer);
    const std::string from = R"("last_point": 1)";
    j.replace(j.find(from), from.size(), R"("last_point": 600)");
    return fromJson(j);
  };
  const Translation smooth = fromJson(site(kGround, 787, kLayer));
  ASSERT_TRUE(smooth.ok());
  struct Slide {
    double area = 0.0;
    Vec centroid = Vec::Zero();
    double thickness = 0.0;  // largest distance from the line z = 900 - 170 x / 300
  };
  auto slideOf = [](const Translation& tr) {
    const BuiltCase b = buildCase(tr.spec);
    Slide s;
    long n = 0;
    const Vec along = Vec(300.0, -170.0).normalized(), up(-along[1], along[0]);
    for (std::size_t i = 0; i < b.particles.size(); ++i) {
      if (b.particles.kind[i] != 0 || b.particles.material[i] != 1) continue;
      const Vec p(b.particles.r[0][i], b.particles.r[kVertical][i]);
      s.area += 4.0;
      s.centroid += p;
      s.thickness = std::max(s.thickness, (p - Vec(0.0, 900.0)).dot(up));
      ++n;
    }
    s.centroid /= static_cast<double>(n);
    return s;
  };
  const Slide flat = slideOf(smooth);
  for (const auto& [name, zs] : {std::pair{"noisy", z}, std::pair{"jagged", sorted}}) {
    const Translation t = survey(zs);
    ASSERT_TRUE(t.ok()) << name << ": " << formatErrors(t.errors);
    const Slide rough = slideOf(t);
    std::printf(
        "slide on the %s survey: %.0f m2, centroid (%.2f, %.2f) m, %.2f m thick; "
        "on the smooth bank: %.0f m2, (%.2f, %.2f) m, %.2f m\n",
        name, rough.area, rough.centroid[0], rough.centroid[1], rough.thickness, flat.area,
        flat.centroid[0], flat.centroid[1], flat.thickness);
    EXPECT_NEAR(rough.area, 6000.0, 60.0) << name;
    EXPECT_NEAR(rough.centroid[0], flat.centroid[0], 0.5) << name;  // a quarter spacing
    EXPECT_NEAR(rough.centroid[1], flat.centroid[1], 0.5) << name;
    EXPECT_NEAR(rough.thickness, flat.thickness, 1.0) << name;  // half a spacing
  }
}

// The layer's thickness is fitted to the nearer of the two lattice counts
// around the target: on a bank of slope 1.1 at dx = 8 m the layer's top runs
// near a lattice diagonal and points enter three at a time. 1.05e7 m3 on a
// 1000 m front (164 particles of 64 m2) was refused before 2026-12-23 (third
// session): the first count at or above the target was 166 (+1.2 %); 163
// (-0.6 %) is taken now.
TEST(Site, ALayerTakesTheNearerLatticeCountAroundItsArea) {
  const char* gorge =
      R"([{"x": 0, "z": 1000}, {"x": 400, "z": 560}, {"x": 440, "z": 560}, {"x": 700, "z": 900}])";
  std::string j = site(gorge, 700,
                       R"({"bank": "left", "z_bottom": 700, "z_top": 950, "volume": 1.05e7,
                           "width": 1000})");
  j.replace(j.find(R"("dx": 2)"), 7, R"("dx": 8)");
  const Translation t = fromJson(j);
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  const BuiltCase b = buildCase(t.spec);
  long slide = 0;
  for (std::size_t i = 0; i < b.particles.size(); ++i)
    slide += b.particles.kind[i] == 0 && b.particles.material[i] == 1;
  EXPECT_EQ(slide, 163);  // the target 164 is not on the lattice; 166 is the next count up
  EXPECT_LE(std::abs(slide * 64.0 - 10500.0), 0.01 * 10500.0);
}

// The front probe follows the first slide, a polygon as well as a layer:
// its material, towards its initial velocity, or without one from its
// centroid towards the valley floor (the middle of the lowest stretch).
// Before 2026-12-23 (third session) a polygon slide left the front on every
// fluid towards +x: the water's front.
TEST(Site, TheFrontFollowsAPolygonSlideItsWay) {
  auto withPolygon = [](const std::string& polygon, const std::string& velocity) {
    std::string j = site(kGround, 787, kLayer);
    const std::string from = R"("layer": )" + std::string(kLayer);
    j.replace(j.find(from), from.size(),
              R"("polygon": {"vertices": )" + polygon + "}" +
                  (velocity.empty() ? "" : R"(, "velocity": )" + velocity));
    return j;
  };
  // On the right bank (the floor is x = 300 to 340 m, its middle 320 m), at rest.
  const char* right =
      R"([{"x": 500, "z": 860}, {"x": 480, "z": 846}, {"x": 470, "z": 860}, {"x": 490, "z": 875}])";
  Translation t = fromJson(withPolygon(right, ""));
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  EXPECT_EQ(t.spec.probes.front_material, 1);
  EXPECT_TRUE(t.spec.probes.front_negative);
  // The same slide thrown towards +x (up its own bank): its velocity says.
  t = fromJson(withPolygon(right, R"({"x": 5, "z": 0})"));
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  EXPECT_FALSE(t.spec.probes.front_negative);
  // On the left bank, at rest: towards +x.
  const char* left =
      R"([{"x": 100, "z": 844}, {"x": 120, "z": 833}, {"x": 130, "z": 850}, {"x": 110, "z": 860}])";
  t = fromJson(withPolygon(left, ""));
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  EXPECT_EQ(t.spec.probes.front_material, 1);
  EXPECT_FALSE(t.spec.probes.front_negative);
  // The flume's slide (a polygon launched down its ramp towards +x).
  const Translation flume = loadCaseFile(testing::sourcePath("cases/impulse-flume.json"));
  ASSERT_TRUE(flume.ok()) << formatErrors(flume.errors);
  EXPECT_EQ(flume.spec.probes.front_material, 1);
  EXPECT_FALSE(flume.spec.probes.front_negative);
}

// With two slides of one material the front is the first slide's own: its
// region (front_region), whose particles the probe follows by id. A second
// slide on the opposite bank, running towards -x, was read as the first
// one's front until 2026-12-24 (the Pontesei section at dx = 4 m: "front
// farthest at x = 548.7 m at t = 2.9 s", the second slide's upper edge, while
// the first slide's front stops near 490 m).
TEST(Site, TheFrontIsTheFirstSlidesEvenWithASecondOfItsMaterial) {
  std::string j = site(kGround, 787, kLayer);
  const std::string banks = R"("banks": [{"name": "left", "first_point": 0, "last_point": 1}])";
  j.replace(j.find(banks), banks.size(),
            R"("banks": [{"name": "left", "first_point": 0, "last_point": 1},
                         {"name": "right", "first_point": 2, "last_point": 3}])");
  const std::string slides =
      R"("landslides": [{"material": "slide", "layer": )" + std::string(kLayer) + "}";
  j.replace(j.find(slides), slides.size(),
            slides + R"(, {"material": "slide", "layer": {"bank": "right", "z_bottom": 800,
                         "z_top": 870, "volume": 1e6, "width": 500}})");
  j.replace(j.find(R"("duration": 1)"), 13, R"("duration": 0.05)");
  const Translation t = fromJson(j);
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  ASSERT_EQ(t.spec.regions.size(), 3u);  // the two slides, then the water
  EXPECT_EQ(t.spec.probes.front_material, 1);
  EXPECT_EQ(t.spec.probes.front_region, 0);
  EXPECT_FALSE(t.spec.probes.front_negative);  // the first slide's way: down the left bank
  const BuiltCase b = buildCase(t.spec);
  ASSERT_EQ(b.region_ids.size(), 3u);
  double first_max = -1e9, second_min = 1e9, second_max = -1e9;
  for (std::size_t i = 0; i < b.particles.size(); ++i) {
    const std::uint64_t id = b.particles.id[i];
    const double x = b.particles.r[0][i];
    if (id >= b.region_ids[0][0] && id < b.region_ids[0][1]) first_max = std::max(first_max, x);
    if (id >= b.region_ids[1][0] && id < b.region_ids[1][1]) {
      EXPECT_EQ(b.particles.material[i], 1);
      second_min = std::min(second_min, x);
      second_max = std::max(second_max, x);
    }
  }
  ASSERT_LT(first_max, 300.0);   // on the left bank
  ASSERT_GT(second_min, 340.0);  // on the right bank, and reaching farther in x
  ASSERT_GT(second_max, first_max + 100.0);
  Simulation sim(t.spec);
  Observer none;
  sim.run(none);  // 0.05 s: the slides have moved by less than 0.1 m
  EXPECT_NEAR(sim.sample().front, first_max + 1.0, 0.5);  // + dx/2
}

// A site without a slide (a rock falling into the lake) has no front: the
// water's farthest particle is the lake's edge, which was reported as "front
// farthest at x = 422 m at t = 0 s" until 2026-12-24. The series reads -inf
// (no particle), which the summaries leave out.
TEST(Site, ASiteWithoutASlideHasNoFront) {
  std::string j = site(kGround, 787, kLayer);
  const std::string slides =
      R"("landslides": [{"material": "slide", "layer": )" + std::string(kLayer) + "}],";
  ASSERT_NE(j.find(slides), std::string::npos);
  j.erase(j.find(slides), slides.size());
  j.replace(j.find(R"("duration": 1)"), 13, R"("duration": 0.05)");
  const Translation t = fromJson(j);
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  EXPECT_EQ(t.spec.probes.front_region, ProbeSettings::kNoFront);
  Simulation sim(t.spec);
  Observer none;
  sim.run(none);
  EXPECT_EQ(sim.sample().front, -std::numeric_limits<double>::infinity());
  // With a slide the front is the slide's (the test above), finite.
  const Translation with = fromJson(site(kGround, 787, kLayer));
  ASSERT_TRUE(with.ok());
  EXPECT_EQ(with.spec.probes.front_region, 0);
}

// A body above the fluid gains speed falling onto it, and the sound speed
// must stay ten times above that: a rock with its base 63 m above the lake,
// thrown at 18 m/s, meets it at sqrt(18^2 + 2 g 63) = 39.5 m/s; until
// 2026-12-24 only its 18 m/s counted (c = 236 m/s, Mach 0.17 at impact).
TEST(Site, ABodyFallingOntoTheLakeRaisesTheSoundSpeedToItsImpactSpeed) {
  std::string j = site(kGround, 787, kLayer);
  const std::string slides =
      R"("landslides": [{"material": "slide", "layer": )" + std::string(kLayer) + "}],";
  j.replace(
      j.find(slides), slides.size(),
      R"("bodies": [{"model": "BODY_PARTICLES", "density": 2600, "velocity": {"x": 15, "z": -10},
                "shapes": [{"box": {"center": {"x": 150, "z": 860}, "width": 30, "height": 20}}]}],)");
  const Translation t = fromJson(j);
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  const double impact = std::sqrt(15.0 * 15.0 + 10.0 * 10.0 + 2.0 * 9.81 * (850.0 - 787.0));
  EXPECT_NEAR(chooseSoundSpeed(t.spec), 10.0 * impact, 1e-9 * impact);
  // Released in the lake it falls onto nothing: c stays 10 sqrt(g H) of the
  // 57 m deep lake, 236 m/s (its own 18 m/s is less than sqrt(g H)).
  const std::string high = R"({"x": 150, "z": 860})";
  j.replace(j.find(high), high.size(), R"({"x": 320, "z": 770})");  // in the lake
  const Translation low = fromJson(j);
  ASSERT_TRUE(low.ok()) << formatErrors(low.errors);
  EXPECT_NEAR(chooseSoundSpeed(low.spec), 10.0 * std::sqrt(9.81 * (787.0 - 730.0)), 1e-9);
  // With the slide on the left bank (its top at 916 m) and the rock over the
  // lake near the right shore (x = 405-435 m, base 935 m): it falls onto the
  // lake's 787 m, not the slide's top, 148 m: 56.8 m/s, c = 568 m/s (the
  // highest fluid anywhere gave 19 m of fall and left c at the 427 m/s of
  // the fluid's height).
  std::string both = site(kGround, 787, kLayer);
  const std::string probes = R"("probes": )";
  both.replace(
      both.find(probes), probes.size(),
      R"("bodies": [{"model": "BODY_PARTICLES", "density": 2600, "velocity": {"x": 15, "z": -10},
                  "shapes": [{"box": {"center": {"x": 420, "z": 945}, "width": 30, "height": 20}}]}],
                  "probes": )");
  const Translation over = fromJson(both);
  ASSERT_TRUE(over.ok()) << formatErrors(over.errors);
  const double fall = std::sqrt(15.0 * 15.0 + 10.0 * 10.0 + 2.0 * 9.81 * (935.0 - 787.0));
  EXPECT_NEAR(chooseSoundSpeed(over.spec), 10.0 * fall, 1e-9 * fall);
}

TEST(Site, InvalidSitesNameTheField) {
  EXPECT_TRUE(hasError(fromJson(site(kGround, 720, kLayer)), "site.water_level", "floor"));
  EXPECT_TRUE(hasError(fromJson(site(kGround, 885, kLayer)), "site.water_level",
                       "is 885 m, above the right rim of the ground at 880 m"));
  // Above both rims: both named, and the lower, which bounds the level (before
  // 2026-12-23, third session, only the left one was named).
  EXPECT_TRUE(hasError(fromJson(site(kGround, 905, kLayer)), "site.water_level",
                       "is 905 m, above both rims of the ground (left 900 m, right 880 m): it "
                       "must be below the lower, 880 m"));
  const char* crossing =
      R"([{"x": 0, "z": 900}, {"x": 300, "z": 730}, {"x": 100, "z": 700}, {"x": 200, "z": 950}])";
  EXPECT_TRUE(hasError(fromJson(site(crossing, 787, kLayer)), "site.ground", "intersects"));
  const char* reversed =
      R"([{"x": 560, "z": 880}, {"x": 340, "z": 730}, {"x": 300, "z": 730}, {"x": 0, "z": 900}])";
  EXPECT_TRUE(hasError(fromJson(site(reversed, 787, kLayer)), "site.ground", "left to right"));
  // The bank spans 730..900 m: a layer up to 950 m does not lie on it.
  EXPECT_TRUE(hasError(
      fromJson(
          site(kGround, 787,
               R"({"bank": "left", "z_bottom": 790, "z_top": 950, "volume": 3e6, "width": 500})")),
      "landslides[0].layer", "spans"));
  // Far too much material for a 200 m stretch.
  EXPECT_TRUE(hasError(
      fromJson(
          site(kGround, 787,
               R"({"bank": "left", "z_bottom": 790, "z_top": 890, "volume": 3e9, "width": 500})")),
      "landslides[0].layer.volume", "does not fit"));
  EXPECT_TRUE(hasError(
      fromJson(site(
          kGround, 787,
          R"({"bank": "nowhere", "z_bottom": 790, "z_top": 890, "volume": 3e6, "width": 500})")),
      "landslides[0].layer.bank", "nowhere"));
  // A slide polygon outside a given domain.
  std::string j = site(kGround, 787, kLayer);
  j.replace(
      j.find(R"("landslides")"), 0,
      R"("domain": {"lower": {"x": -20, "z": 700}, "upper": {"x": 580, "z": 905}, "left": "WALL_OPEN", "right": "WALL_OPEN", "bottom": "WALL_OPEN"}, )");
  EXPECT_TRUE(hasError(fromJson(j), "landslides[0].layer", "outside the domain"));
  // A ground point typed 1e7 instead of 300: a derived domain of 5.7e8 lattice
  // cells is refused naming the ground, and at once (fitting the slide layer
  // on that lattice used to run for hours), with no follow-up error about the
  // bank the probe names.
  const char* far =
      R"([{"x": 0, "z": 900}, {"x": 1e7, "z": 730}, {"x": 1.00004e7, "z": 730}, {"x": 1.00006e7, "z": 880}])";
  const Translation t = fromJson(site(far, 787, kLayer));
  EXPECT_TRUE(hasError(t, "site.ground", "lattice cells")) << formatErrors(t.errors);
  EXPECT_FALSE(findError(t, "probes.runup[0].bank")) << formatErrors(t.errors);
}

// Probes are named in results and summaries: their own name, else the bank a
// run-up probe names, else by kind and index.
TEST(Site, ProbesAreNamed) {
  std::string j = site(kGround, 787, kLayer);
  j.replace(
      j.find(R"("probes": {"runup": [{"bank": "left"}]})"), 39,
      R"("probes": {"runup": [{"bank": "left"}, {"name": "right", "line": [{"x": 400, "z": 750}, {"x": 560, "z": 880}]}, {"line": [{"x": 400, "z": 750}, {"x": 560, "z": 880}]}],
                "gauges": [{"x": 320, "name": "mid_lake"}, {"x": 380}],
                "crests": [{"x": 555}, {"x": 550, "name": "rim"}]})");
  const Translation t = fromJson(j);
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  const Case& c = t.spec;
  ASSERT_EQ(c.probes.runup.size(), 3u);
  EXPECT_EQ(c.probes.runup[0].name, "left");
  EXPECT_EQ(c.probes.runup[1].name, "right");
  EXPECT_EQ(c.probes.runup[2].name, "bank2");
  EXPECT_EQ(c.probes.gauge_names, (std::vector<std::string>{"mid_lake", "gauge1"}));
  ASSERT_EQ(c.probes.crests.size(), 2u);
  EXPECT_EQ(c.probes.crests[0].name, "crest0");
  EXPECT_EQ(c.probes.crests[1].name, "rim");
}

// probes.stop_when names its probes as a job summary does and is checked
// field by field; it changes no step of a run, so a continuation may change
// or drop it.
TEST(Site, StopLimitsNameTheirProbesAndAreCheckedFieldByField) {
  std::string j = site(kGround, 787, kLayer);
  const std::string probes = R"("probes": {"runup": [{"bank": "left"}]})";
  const std::size_t at = j.find(probes);
  ASSERT_NE(at, std::string::npos);
  auto with = [&](const std::string& stop) {
    std::string k = j;
    k.replace(
        at, probes.size(),
        R"("probes": {"runup": [{"bank": "left"}], "gauges": [{"x": 320, "name": "mid_lake"}, {"x": 380}],
                 "crests": [{"x": 555, "name": "rim"}, {"x": 500}], "stop_when": )" +
            stop + "}");
    return k;
  };
  const Translation t = fromJson(with(R"({"runup_above": [{"probe": "left", "elevation": 850}],
      "gauge_above": [{"probe": "gauge1", "elevation": 800}],
      "water_above": [{"x1": 380, "x2": 420, "elevation": 810}, {"x1": 400, "x2": 400, "elevation": 820}],
      "overtopping_above": [{"probe": "crest1", "volume": 0}, {"probe": "rim", "volume": 12.5}]})"));
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  const StopLimits& st = t.spec.probes.stop;
  ASSERT_EQ(st.runup.size(), 1u);
  EXPECT_EQ(st.runup[0].index, 0);
  EXPECT_EQ(st.runup[0].elevation, 850.0);
  ASSERT_EQ(st.gauges.size(), 1u);
  EXPECT_EQ(st.gauges[0].index, 1);
  ASSERT_EQ(st.water.size(), 2u);
  EXPECT_EQ(st.water[1].x1, 400.0);
  EXPECT_EQ(st.water[1].x2, 400.0);
  ASSERT_EQ(st.overtopping.size(), 2u);
  EXPECT_EQ(st.overtopping[0].index, 1);
  EXPECT_EQ(st.overtopping[0].volume, 0.0);
  EXPECT_EQ(st.overtopping[1].index, 0);
  EXPECT_EQ(st.overtopping[1].volume, 12.5);
  EXPECT_NE(st.key().find("o1>"), std::string::npos);  // a checkpoint tells the limits apart
  EXPECT_FALSE(st.key().empty());
  EXPECT_TRUE(fromJson(j).spec.probes.stop.empty());

  const Translation bad = fromJson(with(R"({"runup_above": [{"probe": "right", "elevation": 850}],
      "gauge_above": [{"probe": "mid_lake", "elevation": "Infinity"}, {"probe": "nope", "elevation": 1}],
      "water_above": [{"x1": 420, "x2": 380, "elevation": 810}, {"x1": -1e6, "x2": 400, "elevation": 820}],
      "overtopping_above": [{"probe": "dam", "volume": 1}, {"probe": "rim", "volume": -1},
                            {"probe": "rim", "volume": "NaN"}]})"));
  EXPECT_TRUE(hasError(bad, "probes.stop_when.runup_above[0].probe",
                       "'right' is not the name of a run-up probe of probes ('left')"))
      << formatErrors(bad.errors);
  EXPECT_TRUE(hasError(bad, "probes.stop_when.gauge_above[0].elevation", "finite"));
  EXPECT_TRUE(hasError(bad, "probes.stop_when.gauge_above[1].probe", "('mid_lake', 'gauge1')"));
  EXPECT_TRUE(hasError(bad, "probes.stop_when.water_above[0].x2", "must be >= x1 (420)"));
  EXPECT_TRUE(hasError(bad, "probes.stop_when.water_above[1].x1", "must be in ["));
  EXPECT_TRUE(hasError(bad, "probes.stop_when.overtopping_above[0].probe",
                       "'dam' is not the name of a crest of probes ('rim', 'crest1')"));
  EXPECT_TRUE(hasError(bad, "probes.stop_when.overtopping_above[1].volume",
                       "is -1, must be a finite volume >= 0 (m2/m)"));
  EXPECT_TRUE(hasError(bad, "probes.stop_when.overtopping_above[2].volume", "must be a finite"));
  EXPECT_EQ(bad.errors.size(), 8u) << formatErrors(bad.errors);

  // A run on with the limits changed or dropped is the same run.
  std::string longer = with(R"({"runup_above": [{"probe": "left", "elevation": 900}]})");
  const std::string d = "\"duration\": ";
  const std::size_t dur = longer.find(d);
  ASSERT_NE(dur, std::string::npos);
  longer.insert(dur + d.size(), "1");  // 60 s -> 160 s, say
  EXPECT_EQ(extensionDifference(with(R"({"runup_above": [{"probe": "left", "elevation": 850}]})"),
                                longer),
            "");
  EXPECT_EQ(scenarioDifference(with(R"({"gauge_above": [{"probe": "gauge1", "elevation": 1}]})"),
                               with("{}")),
            "");
}

// A site's domain is derived from dx; with dx refused the one error is dx's (it
// also said "domain.upper.x: must be greater than domain.lower.x" for a domain
// the user never wrote).
TEST(Site, ABadSpacingIsTheOnlyErrorOfADerivedDomain) {
  std::string j = site(kGround, 787, kLayer);
  j.replace(j.find("\"dx\": 2"), 7, "\"dx\": -1");
  const Translation t = fromJson(j);
  EXPECT_TRUE(hasError(t, "numerics.dx", "must be in (0")) << formatErrors(t.errors);
  for (const FieldError& e : t.errors)
    EXPECT_EQ(e.field.rfind("domain", 0), std::string::npos) << formatErrors(t.errors);
}

// A slide polygon with a vertex beyond the ground's x range hangs over
// nothing; the derived domain would grow to hold it (scripts/fuzz-cases: a
// vertex at x = 3141 m on a 25 m flume made 540,000 particles).
TEST(Site, ASlidePolygonBeyondTheGroundIsRefused) {
  const std::string slide = R"({"polygon": {"vertices": [{"x": 100, "z": 850}, {"x": 140, "z": 830},
      {"x": 140, "z": 860}, {"x": 100, "z": 880}]}})";
  std::string j = site(kGround, 787, kLayer);
  j.replace(j.find(R"("layer": )"), std::string(R"("layer": )").size() + std::string(kLayer).size(),
            slide.substr(1, slide.size() - 2));
  const Translation ok = fromJson(j);
  EXPECT_TRUE(ok.ok()) << formatErrors(ok.errors);
  j.replace(j.find(R"("x": 140, "z": 830)"), 8, R"("x": 1400)");
  const Translation t = fromJson(j);
  EXPECT_TRUE(
      hasError(t, "landslides[0].polygon.vertices[1]", "beyond the ground's x range [0, 560]"))
      << formatErrors(t.errors);
}

TEST(Site, ACrestWithAnElevationIsADamHoldingTheWaterUpstream) {
  std::string j = site(kGround, 787, kLayer);
  j.replace(j.find(R"("probes": {)"), 11,
            R"("probes": {"crests": [{"name": "dam", "x": 320, "elevation": 800}], )");
  const Translation t = fromJson(j);
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  ASSERT_EQ(t.spec.terrain.size(), 3u);                       // the ground and the dam's two faces
  const double thick = 2.0 * t.spec.terrain[0].layers * 2.0;  // 2 x layers x dx
  const auto& dam = t.spec.terrain[1].points;
  EXPECT_EQ(dam.front()[0], 320.0);
  EXPECT_LT(dam.front()[1], 730.0);             // from below the ground ...
  EXPECT_EQ(dam.back()[1], 800.0);              // ... up to the crest
  const auto& back = t.spec.terrain[2].points;  // the downstream face, down
  EXPECT_EQ(back.front()[0], 320.0 + thick);
  EXPECT_EQ(back.front()[1], 800.0);
  EXPECT_LT(back.back()[1], 730.0);
  EXPECT_EQ(t.spec.terrain[1].solid, thick);
  EXPECT_EQ(t.spec.terrain[2].solid, thick);
  EXPECT_FALSE(std::isfinite(t.spec.terrain[0].solid));  // the ground's is unbounded
  const FluidRegion& water = t.spec.regions.back();
  for (const Vec& p : water.polygon) EXPECT_LE(p[0], 320.0);  // upstream only
  std::string low = j;
  low.replace(low.find(R"("elevation": 800)"), 16, R"("elevation": 780)");
  EXPECT_TRUE(hasError(fromJson(low), "probes.crests[0].elevation", "above site.water_level"));
  // A dam on the slide's bank above the lake holds no water.
  std::string dry = j;
  dry.replace(dry.find(R"("x": 320, "elevation": 800)"), 26, R"("x": 50, "elevation": 900)");
  EXPECT_TRUE(hasError(fromJson(dry), "site.water_level", "leaves no water upstream of the dam"))
      << formatErrors(fromJson(dry).errors);
}

// A reservoir held by its dam: an along-valley section whose ground falls
// below the filling level downstream of the dam (refused as "above the right
// rim of the ground" until 2026-12-24, when the water had to be held by the
// ground on both sides). A surge of water dropped into the lake overtops the
// dam and runs down its downstream face; none of it comes back upstream
// through the dam (until 2026-12-24 the terrain guard put water that ran down
// the far face back upstream: a dam was one line, and fluid more than dx
// behind it was taken for fluid inside it).
TEST(Site, AnAlongValleySectionHeldByItsDamOvertopsItDownstream) {
  const std::string j = R"({
    "materials": [{"name": "water", "density": 1000}],
    "site": {"ground": [{"x": 0, "z": 0.8}, {"x": 0.05, "z": 0}, {"x": 2.0, "z": 0}],
             "water_level": 0.25, "banks": [{"name": "left", "first_point": 0, "last_point": 1}]},
    "fluids": [{"material": "water",
                "rectangle": {"lower": {"x": 0.2, "z": 0.3}, "upper": {"x": 0.5, "z": 0.7}}}],
    "numerics": {"dx": 0.02, "duration": 1.2},
    "output": {"snapshot_interval": 0.01, "probe_interval": 0.01},
    "probes": {"crests": [{"name": "dam", "x": 1.0, "elevation": 0.3}]}})";
  std::string no_dam = j;
  no_dam.replace(no_dam.find(R"(, "elevation": 0.3)"), 18, "");
  EXPECT_TRUE(hasError(fromJson(no_dam), "site.water_level", "above the right rim"));
  std::string at_end = j;
  at_end.replace(at_end.find(R"("x": 1.0, "elevation")"), 10, R"("x": 1.95,)");
  EXPECT_TRUE(hasError(fromJson(at_end), "probes.crests[0].x", "0.12 m thick"))
      << formatErrors(fromJson(at_end).errors);
  const Translation t = fromJson(j);
  ASSERT_TRUE(t.ok()) << formatErrors(t.errors);
  const double x0 = 1.0, x1 = x0 + t.spec.terrain[2].points.front()[0] - 1.0, top = 0.3;
  ASSERT_NEAR(x1 - x0, 0.12, 1e-12);                                       // 2 x 3 layers x 0.02 m
  for (const Vec& p : t.spec.regions.back().polygon) EXPECT_LE(p[0], x0);  // the lake
  // Each snapshot's fluid below the crest: which side of the dam it is on.
  struct Sides : Observer {
    double x0, x1, top;
    std::map<std::int64_t, int> side;  // -1 upstream, +1 downstream
    int crossings = 0, downstream_most = 0;
    void onSnapshot(const Snapshot& s) override {
      std::map<std::int64_t, int> now;
      int down = 0;
      for (std::size_t i = 0; i < s.count; ++i) {
        if (s.kind[i] != static_cast<std::int32_t>(Kind::kFluid)) continue;
        const double x = s.position[kDim * i], z = s.position[kDim * i + kVertical];
        if (z >= top) continue;
        const int k = x < x0 ? -1 : x > x1 ? 1 : 0;
        if (k == 0) continue;
        now[s.id[i]] = k;
        down += k > 0;
        // 0.01 s between snapshots: at a few m/s a particle moves a few cm,
        // less than the dam's 0.12 m; below the crest the only way across is
        // through it.
        auto it = side.find(s.id[i]);
        if (it != side.end() && it->second != k) ++crossings;
      }
      side = std::move(now);
      downstream_most = std::max(downstream_most, down);
    }
  } sides;
  sides.x0 = x0;
  sides.x1 = x1;
  sides.top = top;
  Simulation sim(t.spec);
  const RunSummary sum = sim.run(sides);
  EXPECT_EQ(sides.crossings, 0);
  EXPECT_GT(sides.downstream_most, 40);          // it did overtop: 0.016 m2 and more below
  EXPECT_GT(sim.sample().overtopping[0], 0.03);  // m2/m (0.056 at 1.5 s)
  EXPECT_LT(sum.ground_returns, 100);            // 10 at 1.5 s
}

TEST(Site, OversizedGeometryIsRejectedBeforeAnyGeometricCheck) {
  std::string ground = "[";
  for (int k = 0; k < 20001; ++k)
    ground += (k ? "," : "") + std::string(R"({"x": )") + std::to_string(k) + R"(, "z": 0})";
  ground += "]";
  const Translation t = fromJson(site(ground, 787, kLayer));
  EXPECT_TRUE(hasError(t, "site.ground", "at most 10000")) << formatErrors(t.errors);
}

TEST(Site, RheologyIsValidated) {
  std::string j = site(kGround, 787, kLayer);
  j.replace(j.find(R"("consistency": 1000)"), 19, R"("consistency": -1)");
  EXPECT_TRUE(hasError(fromJson(j), "materials[1].rheology.consistency", "(0,"));
}

// Controlled slip: the layer law defaults to the material's rheology, its
// fields are range-checked by name, and it is refused where it cannot act.
TEST(Scenario, ControlledSlipTakesTheMaterialsLawAndNamesBadFields) {
  auto material = [](const std::string& extra) {
    return std::string(R"({
  "domain": {"lower": {"x": 0, "z": 0}, "upper": {"x": 1, "z": 1}},
  "materials": [{"name": "mud", "density": 1800,
                 "rheology": {"model": "RHEOLOGY_HERSCHEL_BULKLEY", "yield_stress": 200,
                              "consistency": 20}, )") +
           extra + R"(}],
  "fluids": [{"rectangle": {"lower": {"x": 0, "z": 0.1}, "upper": {"x": 0.5, "z": 0.5}}}],
  "terrain": [{"points": [{"x": 0.1, "z": 0.1}, {"x": 0.9, "z": 0.1}]}],
  "numerics": {"dx": 0.02, "duration": 1}
})";
  };
  const Translation ok = fromJson(material(
      R"("terrain_condition": "WALL_CONTROLLED_SLIP", "wall_stress": {"layer_thickness": 0.01, "yield_stress": 50})"));
  ASSERT_TRUE(ok.errors.empty()) << ok.errors.front().field << ": " << ok.errors.front().message;
  const Material& m = ok.spec.materials[0];
  EXPECT_EQ(m.terrain, TerrainContact::kControlledSlip);
  EXPECT_DOUBLE_EQ(m.wall_stress.layer_thickness, 0.01);
  EXPECT_DOUBLE_EQ(m.wall_stress.law.yield_stress, 50.0);
  EXPECT_DOUBLE_EQ(m.wall_stress.law.consistency, 20.0);  // the material's
  EXPECT_DOUBLE_EQ(m.wall_stress.law.flow_index, 1.0);

  EXPECT_TRUE(hasError(fromJson(material(R"("terrain_condition": "WALL_CONTROLLED_SLIP")")),
                       "materials[0].wall_stress.layer_thickness", "required"));
  EXPECT_TRUE(hasError(
      fromJson(material(
          R"("terrain_condition": "WALL_CONTROLLED_SLIP", "wall_stress": {"layer_thickness": -1})")),
      "materials[0].wall_stress.layer_thickness", "(0,"));
  EXPECT_TRUE(hasError(
      fromJson(material(
          R"("terrain_condition": "WALL_CONTROLLED_SLIP", "wall_stress": {"layer_thickness": 0.01, "flow_index": 5})")),
      "materials[0].wall_stress.flow_index", "[0.1, 2]"));
  EXPECT_TRUE(hasError(fromJson(material(R"("wall_stress": {"layer_thickness": 0.01})")),
                       "materials[0].wall_stress", "WALL_CONTROLLED_SLIP"));
  // Without terrain it would do nothing: refused.
  std::string bare = kValid;
  bare.replace(bare.find(R"("density": 1000})"), 16,
               R"("density": 1000, "terrain_condition": "WALL_CONTROLLED_SLIP",
                  "wall_stress": {"layer_thickness": 0.01}})");
  EXPECT_TRUE(hasError(fromJson(bare), "materials[0].terrain_condition", "has none"));
  std::string side = kValid;
  side.replace(side.find(R"("upper": {"x": 1, "z": 1}})"), 26,
               R"("upper": {"x": 1, "z": 1}, "left": "WALL_CONTROLLED_SLIP"})");
  EXPECT_TRUE(hasError(fromJson(side), "domain.left", "terrain only"));
}

}  // namespace
}  // namespace slidewave::scenario
