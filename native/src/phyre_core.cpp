// PHYRE's ball-tier simulation on Box2D 2.3.2 (pybox2d's sdist from PyPI; PHYRE itself pins the
// 2018 commit 33af62e, see docs/phyre.md "Box2D"), one task and many actions per call. It mirrors PHYRE's simulator (github facebookresearch/phyre, src/simulator):
//  - world set-up: thrift_box2d_conversion.cpp (units, materials, body and fixture order),
//  - stepping and the success rule: task_utils.cpp/.h (1/60 s, 15/20 iterations, 180 steps),
//  - the goal test: task_validation.cpp (IsTouching contacts; two balls: centre distance).
// Every float operation that reaches Box2D is the one PHYRE performs, in the same order; on PHYRE's
// own Box2D a rollout followed PHYRE's bit for bit, on 2.3.2 it does wherever the two Box2Ds agree.
//
// On top of PHYRE's result it reports what an Outcome needs (the action body's first contacts,
// its first collision with a non-wall body, the goal body's first change of motion, poses), and
// it stops early where that changes nothing: once every dynamic body sleeps (a sleeping world
// repeats its last step forever), and once the goal can no longer hold for long enough before the
// last step while every event of the trace is already known.
#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <vector>

#include <nanobind/nanobind.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "Box2D/Box2D.h"

namespace nb = nanobind;

namespace {

// thrift_box2d_conversion.h/.cpp
constexpr float kPixelsInMeter = 6.0;
constexpr float kGravity = -9.8;
constexpr float kDensity = 0.25;
constexpr float kFriction = 0.5;
constexpr float kRestitution = 0.2;
constexpr float kAngularDamping = 0.01;
constexpr float kLinearDamping = 0.0;
// task_utils.h
constexpr unsigned kFps = 60;
constexpr float kTimeStep = 1.0f / kFps;
constexpr unsigned kVelocityIterations = 15;
constexpr unsigned kPositionIterations = 20;
constexpr unsigned kStepsForSolution = 3 * kFps;
// task_validation.cpp: one tenth of a pixel.
constexpr float kBallTouchingThreshold = 0.1 / kPixelsInMeter;

// The chain event: the goal body's velocity, sampled every kChainEvery steps, departs from the
// previous sample's change by more than kChainJerk m/s (or kChainSpinJerk rad/s).
constexpr int kChainEvery = 4;
constexpr double kChainJerk = 0.5;
constexpr double kChainSpinJerk = 0.5;

float p2m(float pixels) { return pixels / kPixelsInMeter; }

struct Shape {
  bool circle;
  double radius;                 // pixels, circles
  std::vector<double> vertices;  // x0, y0, x1, y1, ... pixels relative to the body, polygons
};

struct BodySpec {
  bool dynamic;
  double x, y, angle;
  std::vector<Shape> shapes;
};

// Columns of the integer and float results, one row per action.
// STEPS is PHYRE's stepsSimulated; STEPPED how many steps were actually run (the early exits' saving).
enum IntColumn { STEPS, SOLVED, CONTACT_STEP, COLLISION_STEP, COLLISION_BODY, CHAIN_STEP, STEPPED, INT_COLUMNS };
enum FloatColumn {
  POINT_X, POINT_Y, DV_X, DV_Y, DW, INCOMING_X, INCOMING_Y,
  CHAIN_X, CHAIN_Y, CHAIN_VX, CHAIN_VY, CHAIN_W, FLOAT_COLUMNS
};

b2Body* addBody(b2World& world, const BodySpec& spec) {
  b2BodyDef bodyDef;
  bodyDef.position.Set(p2m(spec.x), p2m(spec.y));
  bodyDef.angle = spec.angle;
  bodyDef.angularDamping = kAngularDamping;
  bodyDef.linearDamping = kLinearDamping;
  if (spec.dynamic) bodyDef.type = b2_dynamicBody;
  b2Body* body = world.CreateBody(&bodyDef);
  for (const Shape& shape : spec.shapes) {
    b2FixtureDef fixture;
    if (spec.dynamic) fixture.density = kDensity;
    fixture.friction = kFriction;
    fixture.restitution = kRestitution;
    b2PolygonShape polygonShape;
    b2CircleShape circleShape;
    if (shape.circle) {
      circleShape.m_radius = p2m(shape.radius);
      fixture.shape = &circleShape;
    } else {
      std::vector<b2Vec2> vertices;
      vertices.reserve(shape.vertices.size() / 2);
      for (size_t k = 0; k + 1 < shape.vertices.size(); k += 2) {
        vertices.emplace_back(p2m(shape.vertices[k]), p2m(shape.vertices[k + 1]));
      }
      polygonShape.Set(vertices.data(), static_cast<int32>(vertices.size()));
      fixture.shape = &polygonShape;
    }
    body->CreateFixture(&fixture);
  }
  return body;
}

class Task {
 public:
  // Bodies in scene order: dynamic flag, pose (x, y, angle in pixels/radians), shapes as
  // (body index, radius or -1 for a polygon, vertex count) with the polygons' vertices flattened.
  Task(const std::vector<uint8_t>& dynamic, const std::vector<double>& poses,
       const std::vector<int32_t>& shapeBody, const std::vector<double>& shapeRadius,
       const std::vector<int32_t>& shapeVertexCount, const std::vector<double>& vertices,
       const std::vector<uint8_t>& wall, int goal1, int goal2)
      : wall_(wall), goal1_(goal1), goal2_(goal2) {
    const size_t n = dynamic.size();
    if (poses.size() != 3 * n || wall.size() != n) throw std::invalid_argument("body arrays differ in length");
    if (shapeRadius.size() != shapeBody.size() || shapeVertexCount.size() != shapeBody.size()) {
      throw std::invalid_argument("shape arrays differ in length");
    }
    if (goal1 < 0 || goal2 < 0 || static_cast<size_t>(goal1) >= n || static_cast<size_t>(goal2) >= n) {
      throw std::invalid_argument("goal body out of range");
    }
    for (size_t i = 0; i < n; ++i) {
      bodies_.push_back({dynamic[i] != 0, poses[3 * i], poses[3 * i + 1], poses[3 * i + 2], {}});
    }
    size_t v = 0;
    for (size_t s = 0; s < shapeBody.size(); ++s) {
      if (shapeBody[s] < 0 || static_cast<size_t>(shapeBody[s]) >= n) throw std::invalid_argument("shape body out of range");
      Shape shape{shapeRadius[s] >= 0, shapeRadius[s], {}};
      if (!shape.circle) {
        const size_t count = static_cast<size_t>(shapeVertexCount[s]);
        if (count < 3 || count > b2_maxPolygonVertices || v + 2 * count > vertices.size()) {
          throw std::invalid_argument("bad polygon");
        }
        shape.vertices.assign(vertices.begin() + v, vertices.begin() + v + 2 * count);
        v += 2 * count;
      }
      bodies_[shapeBody[s]].shapes.push_back(std::move(shape));
    }
    const BodySpec& b1 = bodies_[goal1];
    const BodySpec& b2 = bodies_[goal2];
    twoBalls_ = b1.shapes.size() == 1 && b2.shapes.size() == 1 && b1.shapes[0].circle && b2.shapes[0].circle;
  }

  size_t size() const { return bodies_.size(); }

  // Runs each ball (x, y, r in pixels, flattened) to the end. Returns per action: INT_COLUMNS
  // integers, FLOAT_COLUMNS floats (metres, m/s, rad/s; NaN where absent), one byte per scene
  // body (1 = touched on the first contact step), and the recorded frames (step, then x, y, angle
  // of every body, flattened) when frameEvery > 0.
  std::tuple<std::vector<int32_t>, std::vector<double>, std::vector<uint8_t>, std::vector<std::vector<double>>>
  rollouts(const std::vector<double>& balls, int maxSteps, int frameEvery, int sleepCheckEvery,
           bool stopWhenDecided) const {
    if (balls.size() % 3 != 0) throw std::invalid_argument("balls must be (x, y, r) triples");
    if (sleepCheckEvery < 1) throw std::invalid_argument("sleep_check_every must be positive");
    const size_t count = balls.size() / 3;
    std::vector<int32_t> ints(count * INT_COLUMNS);
    std::vector<double> floats(count * FLOAT_COLUMNS, NAN);
    std::vector<uint8_t> contacts(count * bodies_.size(), 0);
    std::vector<std::vector<double>> frames(frameEvery > 0 ? count : 0);
    for (size_t i = 0; i < count; ++i) {
      const BodySpec ball{true, balls[3 * i], balls[3 * i + 1], 0.0, {Shape{true, balls[3 * i + 2], {}}}};
      run(ball, maxSteps, frameEvery, sleepCheckEvery, stopWhenDecided, &ints[i * INT_COLUMNS], &floats[i * FLOAT_COLUMNS],
          &contacts[i * bodies_.size()], frameEvery > 0 ? &frames[i] : nullptr);
    }
    return {std::move(ints), std::move(floats), std::move(contacts), std::move(frames)};
  }

 private:
  static size_t indexOf(const b2Body* body) { return reinterpret_cast<uintptr_t>(body->GetUserData()); }

  // task_validation.cpp: isTaskInSolvedState for one TOUCHING relation.
  bool goalHolds(const b2Body* body1, const b2Body* body2) const {
    if (twoBalls_) {
      const float r1 = body1->GetFixtureList()->GetShape()->m_radius;
      const float r2 = body2->GetFixtureList()->GetShape()->m_radius;
      const float dx = body1->GetPosition().x - body2->GetPosition().x;
      const float dy = body1->GetPosition().y - body2->GetPosition().y;
      const float distance = std::sqrt(dx * dx + dy * dy);
      return distance < r1 + r2 + kBallTouchingThreshold;
    }
    for (const b2ContactEdge* ce = body1->GetContactList(); ce; ce = ce->next) {
      if (ce->other == body2 && ce->contact->IsTouching()) return true;
    }
    return false;
  }

  void run(const BodySpec& ballSpec, int maxSteps, int frameEvery, int sleepCheckEvery, bool stopWhenDecided,
           int32_t* ints,
           double* floats, uint8_t* touched, std::vector<double>* frames) const {
    b2World world(b2Vec2(0.0f, kGravity));
    std::vector<b2Body*> bodies;
    bodies.reserve(bodies_.size() + 1);
    for (const BodySpec& spec : bodies_) bodies.push_back(addBody(world, spec));
    b2Body* ball = addBody(world, ballSpec);
    bodies.push_back(ball);
    for (size_t k = 0; k < bodies.size(); ++k) bodies[k]->SetUserData(reinterpret_cast<void*>(static_cast<uintptr_t>(k)));
    const b2Body* body1 = bodies[goal1_];
    const b2Body* body2 = bodies[goal2_];

    // Velocities of every body at the start of the current step, while the first collision is open.
    std::vector<b2Vec2> before(bodies.size());
    std::vector<float> beforeSpin(bodies.size());
    unsigned solvedCount = 0;
    bool solved = false, holds = false;
    int contactStep = -1, collisionStep = -1, collisionBody = -1, chainStep = -1;
    double lastV[2] = {0, 0}, lastW = 0, lastDv[2] = {0, 0}, lastDw = 0;
    int step = 0, stepped = 0;
    for (; step < maxSteps; ++step) {
      if (collisionStep < 0) {
        for (size_t k = 0; k < bodies.size(); ++k) {
          before[k] = bodies[k]->GetLinearVelocity();
          beforeSpin[k] = bodies[k]->GetAngularVelocity();
        }
      }
      world.Step(kTimeStep, kVelocityIterations, kPositionIterations);
      ++stepped;
      holds = goalHolds(body1, body2);

      if (contactStep < 0 || collisionStep < 0) {
        // The action body's touching contacts: its first contacts, and its first non-wall one.
        const b2Contact* hit = nullptr;
        size_t hitIndex = 0;
        bool any = false;
        for (const b2ContactEdge* ce = ball->GetContactList(); ce; ce = ce->next) {
          if (!ce->contact->IsTouching()) continue;
          const size_t other = indexOf(ce->other);
          any = true;
          if (contactStep < 0) touched[other] = 1;
          if (collisionStep < 0 && !wall_[other] && (hit == nullptr || other < hitIndex)) {
            hit = ce->contact;
            hitIndex = other;
          }
        }
        if (any && contactStep < 0) contactStep = step;
        if (hit != nullptr) {
          collisionStep = step;
          collisionBody = static_cast<int>(hitIndex);
          recordCollision(*hit, *bodies[hitIndex], *ball, before[hitIndex], beforeSpin[hitIndex],
                          before.back(), floats);
        }
      }

      if (chainStep < 0 && step % kChainEvery == 0) {
        const b2Vec2 v = body1->GetLinearVelocity();
        const double w = body1->GetAngularVelocity();
        const double dv[2] = {v.x - lastV[0], v.y - lastV[1]};
        const double dw = w - lastW;
        if (contactStep >= 0 &&
            (std::hypot(dv[0] - lastDv[0], dv[1] - lastDv[1]) > kChainJerk || std::abs(dw - lastDw) > kChainSpinJerk)) {
          chainStep = step;
          floats[CHAIN_X] = body1->GetPosition().x;
          floats[CHAIN_Y] = body1->GetPosition().y;
          floats[CHAIN_VX] = v.x;
          floats[CHAIN_VY] = v.y;
          floats[CHAIN_W] = w;
        }
        lastV[0] = v.x, lastV[1] = v.y, lastW = w, lastDv[0] = dv[0], lastDv[1] = dv[1], lastDw = dw;
      }

      // task_utils.cpp: solved once the relation has held kStepsForSolution consecutive steps.
      if (holds) {
        if (++solvedCount >= kStepsForSolution) {
          solved = true;
          break;
        }
      } else {
        solvedCount = 0;
      }
      if (stopWhenDecided && frames == nullptr && contactStep >= 0 && collisionStep >= 0 && chainStep >= 0 &&
          step + static_cast<int>(kStepsForSolution - solvedCount) >= maxSteps) {
        // Too few steps are left for the goal to hold long enough, and the trace is complete.
        step = maxSteps;
        break;
      }
      if (frames != nullptr && step % frameEvery == 0) addFrame(step, bodies, frames);
      if (step % sleepCheckEvery == 0 && allAsleep(bodies)) {
        // Frozen from here on: every later step repeats this one's goal state.
        const int remaining = static_cast<int>(kStepsForSolution - solvedCount);
        if (holds && step + remaining < maxSteps) {
          step += remaining;
          solved = true;
        } else {
          step = maxSteps;
        }
        break;
      }
    }
    if (frames != nullptr) addFrame(std::min(step, maxSteps - 1), bodies, frames);
    ints[STEPS] = step;
    ints[SOLVED] = solved;
    ints[CONTACT_STEP] = contactStep;
    ints[COLLISION_STEP] = collisionStep;
    ints[COLLISION_BODY] = collisionBody;
    ints[CHAIN_STEP] = chainStep;
    ints[STEPPED] = stepped;
  }

  static void recordCollision(const b2Contact& contact, const b2Body& other, const b2Body& ball,
                              b2Vec2 otherBefore, float otherSpinBefore, b2Vec2 ballBefore, double* floats) {
    b2WorldManifold manifold;
    contact.GetWorldManifold(&manifold);
    const int points = contact.GetManifold()->pointCount;
    double px = 0, py = 0;
    for (int k = 0; k < points; ++k) px += manifold.points[k].x, py += manifold.points[k].y;
    if (points > 0) {
      floats[POINT_X] = px / points;
      floats[POINT_Y] = py / points;
    } else {
      floats[POINT_X] = ball.GetPosition().x;
      floats[POINT_Y] = ball.GetPosition().y;
    }
    if (other.GetType() == b2_dynamicBody) {
      floats[DV_X] = static_cast<double>(other.GetLinearVelocity().x) - otherBefore.x;
      floats[DV_Y] = static_cast<double>(other.GetLinearVelocity().y) - otherBefore.y;
      floats[DW] = static_cast<double>(other.GetAngularVelocity()) - otherSpinBefore;
    } else {  // a static body does not move: report the action body's own rebound
      floats[DV_X] = static_cast<double>(ball.GetLinearVelocity().x) - ballBefore.x;
      floats[DV_Y] = static_cast<double>(ball.GetLinearVelocity().y) - ballBefore.y;
      floats[DW] = 0.0;
    }
    floats[INCOMING_X] = ballBefore.x;
    floats[INCOMING_Y] = ballBefore.y;
  }

  static bool allAsleep(const std::vector<b2Body*>& bodies) {
    for (const b2Body* body : bodies) {
      if (body->GetType() == b2_dynamicBody && body->IsAwake()) return false;
    }
    return true;
  }

  static void addFrame(int step, const std::vector<b2Body*>& bodies, std::vector<double>* frames) {
    frames->push_back(step);
    for (const b2Body* body : bodies) {
      frames->push_back(body->GetPosition().x);
      frames->push_back(body->GetPosition().y);
      frames->push_back(body->GetAngle());
    }
  }

  std::vector<BodySpec> bodies_;
  std::vector<uint8_t> wall_;
  int goal1_, goal2_;
  bool twoBalls_ = false;
};

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "PHYRE's ball-tier simulator on Box2D 33af62e: one task, many actions per call";
  m.attr("INT_COLUMNS") = static_cast<int>(INT_COLUMNS);
  m.attr("FLOAT_COLUMNS") = static_cast<int>(FLOAT_COLUMNS);
  m.attr("BOX2D_VERSION") = nb::make_tuple(b2_version.major, b2_version.minor, b2_version.revision);
  nb::class_<Task>(m, "Task")
      .def(nb::init<const std::vector<uint8_t>&, const std::vector<double>&, const std::vector<int32_t>&,
                    const std::vector<double>&, const std::vector<int32_t>&, const std::vector<double>&,
                    const std::vector<uint8_t>&, int, int>(),
           nb::arg("dynamic"), nb::arg("poses"), nb::arg("shape_body"), nb::arg("shape_radius"),
           nb::arg("shape_vertex_count"), nb::arg("vertices"), nb::arg("wall"), nb::arg("goal1"), nb::arg("goal2"))
      .def("__len__", &Task::size)
      .def("rollouts", &Task::rollouts, nb::arg("balls"), nb::arg("max_steps"), nb::arg("frame_every") = 0,
           nb::arg("sleep_check_every") = 1,
           nb::arg("stop_when_decided") = true, nb::call_guard<nb::gil_scoped_release>());
}
