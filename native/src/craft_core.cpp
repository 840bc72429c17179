// CRAFT's 2D simulator (github hucvl/craft, commit 85c50b2, data_generation/2d/CRAFT-Box2D) replayed
// from a scene spec, in our own code. What it follows, by file of that repository:
//  - world and stepping: Testbed/Framework/Simulation.cpp/.h (gravity (0, -15), 1/60 s, 8 velocity
//    and 3 position iterations, warm starting, continuous physics and sleeping on, no sub-stepping;
//    an empty static body created with the world);
//  - bodies from the spec: Testbed/Tests/SVQA/ObjectState.h (from_json: body definition, one fixture,
//    SetActive, SetMassData, SetGravityScale; a basket brings a static sensor body right after it);
//  - geometry: Testbed/Tests/SVQA/SimulationObject.h (boxes, 128-gon "circles", triangles whose first
//    vertex's y is truncated to an int, the basket chain, walls and ground as offset boxes);
//  - events: Testbed/Tests/SVQA/SimulationBase.h (BeginContact/EndContact, the 20-step rule that
//    tells a Collision from a StartTouching, the basket sensor's ContainerEndUp, termination at
//    stepCount before that step's touching check) and Testbed/Framework/SVQA/CausalGraph.cpp (events
//    kept in a std::priority_queue ordered by step: the order the nodes are written in).
// Box2D must be built with b2_maxPolygonVertices = 128 (CRAFT's setting) for the 128-gons
// (native/craft.cmake).
#include <cmath>
#include <cstdint>
#include <queue>
#include <stdexcept>
#include <tuple>
#include <vector>

#include <nanobind/nanobind.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "Box2D/Box2D.h"

static_assert(b2_maxPolygonVertices >= 128, "CRAFT's circles are 128-gons: build Box2D with b2_maxPolygonVertices 128");

namespace nb = nanobind;

namespace {

// Shape codes: SimulationObject::Shape.
enum ShapeCode { kCube = 0, kTriangle, kCircle, kRamp, kPlatform, kBasket, kTable, kWallLeft, kWallRight, kGround, kStaticBall };
// Event codes, in the order of CausalEventType.h.
enum EventCode { kStart = 0, kEnd, kCollision, kStartTouching, kEndTouching, kContainerEndUp };

constexpr int kCollisionStepDiff = 20;   // COLLISION_DETECTION_STEP_DIFF
constexpr uint16 kSensorBasket = 0x042;  // SimulationObject::SENSOR_BASKET
// SimulationObject.h redefines M_PI as this float on non-Apple platforms; the ground's rotation and
// the polygons' step angle are computed from it.
constexpr float kPi = 3.14159265f;

// Columns of one object in the flat input: integers first (as doubles), then floats.
enum Column {
  cShape, cSize, cBodyType, cActive, cAwake, cAllowSleep, cBullet, cFixedRotation, cUniqueId,
  cX, cY, cAngle, cVx, cVy, cAngularVelocity, cLinearDamping, cAngularDamping, cGravityScale,
  cFriction, cRestitution, cDensity, cMass, cCenterX, cCenterY, cInertia, kInColumns
};
// Columns of one object's state out: x, y, angle, vx, vy, w, mass, cx, cy, I, awake, active.
constexpr int kOutColumns = 12;

b2Vec2 rotate(const b2Vec2& v, float angle) {
  const float s = std::sin(angle);
  const float c = std::cos(angle);
  return b2Vec2(v.x * c - v.y * s, v.x * s + v.y * c);
}

// A regular n-gon built as CRAFT builds it: the first vertex straight below the centre at an
// integer distance (the radius truncated), each next one the previous rotated by 2*pi/n.
b2PolygonShape regularPolygon(float radius, int n) {
  const float twoPi = 2.0f * kPi;
  const float step = twoPi / n;
  std::vector<b2Vec2> points(n);
  const int y = -radius;  // truncation toward zero, as upstream
  points[0] = b2Vec2(0.0f, static_cast<float>(y));
  b2Vec2 current = points[0];
  for (int i = 1; i < n; ++i) {
    current = rotate(current, step);
    points[i] = current;
  }
  b2PolygonShape shape;
  shape.Set(points.data(), n);
  return shape;
}

b2PolygonShape box(float hx, float hy) {
  b2PolygonShape shape;
  shape.SetAsBox(hx, hy);
  return shape;
}

b2PolygonShape offsetBox(float hx, float hy, b2Vec2 centre, float angle) {
  b2PolygonShape shape;
  shape.SetAsBox(hx, hy, centre, angle);
  return shape;
}

struct AnyShape {
  b2PolygonShape polygon;
  b2ChainShape chain;
  bool isChain = false;
  const b2Shape* get() const { return isChain ? static_cast<const b2Shape*>(&chain) : &polygon; }
};

void makeShape(int code, int size, AnyShape& out) {
  const float length = size == 0 ? 1.0f : 2.0f;
  switch (code) {
    case kCube: out.polygon = box(length, length); return;
    case kTriangle: out.polygon = regularPolygon(length + 1.5f, 3); return;
    case kCircle: out.polygon = regularPolygon(length, 128); return;
    case kRamp: {
      b2Vec2 v[3] = {b2Vec2(3.0f, 0.0f), b2Vec2(0.0f, 3.0f), b2Vec2(0.0f, 0.0f)};
      out.polygon.Set(v, 3);
      return;
    }
    case kPlatform: out.polygon = box(8.0f, 0.5f); return;
    case kTable: out.polygon = box(13.0f, 10.0f); return;
    case kWallLeft: out.polygon = offsetBox(0.20f, 25.0f, b2Vec2(-25.0f, 20.0f), 0.0f); return;
    case kWallRight: out.polygon = offsetBox(0.20f, 25.0f, b2Vec2(25.0f, 20.0f), 0.0f); return;
    case kGround: out.polygon = offsetBox(0.20f, 25.0f, b2Vec2(0.0f, -5.0f), kPi / 2); return;
    case kStaticBall: out.polygon = regularPolygon(3.0f, 128); return;
    case kBasket: {
      b2Vec2 v[4] = {b2Vec2(-3.5f, 3.5f), b2Vec2(-2.5f, -3.5f), b2Vec2(2.5f, -3.5f), b2Vec2(3.5f, 3.5f)};
      out.chain.CreateChain(v, 4);
      out.isChain = true;
      return;
    }
    default: throw std::invalid_argument("unknown CRAFT shape code " + std::to_string(code));
  }
}

struct Event {
  int emitted;  // emission index: CRAFT's addEvent order
  int type;
  int step;
  int a;
  int b;
};

// CausalEvent::Order: a min-heap by step; ties fall as the standard library's heap leaves them.
struct LaterStep {
  bool operator()(const Event& l, const Event& r) const { return l.step > r.step; }
};

struct ObjectTag {
  int uniqueId;
  int basketOf;  // for a sensor body: the uniqueID of its basket; -1 otherwise
};

class Replay : public b2ContactListener {
 public:
  Replay(const std::vector<double>& objects, int stepCount) : world_(b2Vec2(0.0f, -15.0f)), stepCount_(stepCount) {
    if (objects.size() % kInColumns != 0) throw std::invalid_argument("objects: length not a multiple of the columns");
    if (stepCount < 1) throw std::invalid_argument("step_count must be at least 1");
    const size_t n = objects.size() / kInColumns;
    tags_.reserve(2 * n + 1);
    world_.SetContactListener(this);
    b2BodyDef empty;  // Simulation's constructor: a static body with no fixture
    world_.CreateBody(&empty);
    for (size_t i = 0; i < n; ++i) addObject(&objects[i * kInColumns]);
    emit(kStart, -1, -1, -1);
  }

  using Result = std::tuple<std::vector<std::tuple<int, int, int, int, int>>, std::vector<double>, std::vector<double>,
                            std::vector<double>>;

  // `frameEvery` > 0 also records x, y, angle of every object after step 0, frameEvery, 2 frameEvery,
  // ... and the last step (for pictures; it reads the bodies only).
  Result run(int frameEvery) {
    std::vector<double> start = state();
    std::vector<double> frames;
    if (frameEvery > 0) recordFrame(frames);
    const float timeStep = 1.0f / 60.0f;
    std::vector<double> end;
    while (true) {
      world_.SetAllowSleeping(true);
      world_.SetWarmStarting(true);
      world_.SetContinuousPhysics(true);
      world_.SetSubStepping(false);
      world_.Step(timeStep, 8, 3);
      ++step_;
      if (frameEvery > 0 && (step_ % frameEvery == 0 || step_ == stepCount_)) recordFrame(frames);
      if (step_ == stepCount_) {
        end = state();
        emit(kEnd, step_, -1, -1);
        break;
      }
      detectStartTouching();
    }
    std::priority_queue<Event, std::vector<Event>, LaterStep> queue;
    for (const Event& e : emitted_) queue.push(e);
    std::vector<std::tuple<int, int, int, int, int>> ordered;
    ordered.reserve(emitted_.size());
    while (!queue.empty()) {
      const Event& e = queue.top();
      ordered.emplace_back(e.emitted, e.type, e.step, e.a, e.b);
      queue.pop();
    }
    return {std::move(ordered), std::move(start), std::move(end), std::move(frames)};
  }

  void BeginContact(b2Contact* contact) override {
    b2Fixture* fa = contact->GetFixtureA();
    b2Fixture* fb = contact->GetFixtureB();
    b2Fixture* sensor = fa->IsSensor() ? fa : (fb->IsSensor() ? fb : nullptr);
    if (!sensor) {
      open_.push_back({contact, step_});
      return;
    }
    if (sensor->GetFilterData().categoryBits == kSensorBasket) {
      b2Fixture* other = sensor == fa ? fb : fa;
      emit(kContainerEndUp, step_, tag(sensor->GetBody()).basketOf, tag(other->GetBody()).uniqueId);
    }
  }

  void EndContact(b2Contact* contact) override {
    for (auto it = touching_.begin(); it != touching_.end();) {
      if (it->contact == contact) {
        emit(kEndTouching, step_, idA(contact), idB(contact));
        it = touching_.erase(it);
      } else {
        ++it;
      }
    }
    for (auto it = open_.begin(); it != open_.end();) {
      if (it->contact == contact) {
        emit(kCollision, it->step, idA(contact), idB(contact));
        it = open_.erase(it);
      } else {
        ++it;
      }
    }
  }

 private:
  struct Open {
    b2Contact* contact;
    int step;
  };

  void addObject(const double* o) {
    const int shapeCode = static_cast<int>(o[cShape]);
    AnyShape shape;
    makeShape(shapeCode, static_cast<int>(o[cSize]), shape);
    const int bodyType = static_cast<int>(o[cBodyType]);
    if (bodyType < 0 || bodyType > 2) throw std::invalid_argument("bodyType must be 0, 1 or 2");

    b2BodyDef bd;
    bd.type = static_cast<b2BodyType>(bodyType);
    bd.position = b2Vec2(static_cast<float>(o[cX]), static_cast<float>(o[cY]));
    bd.angle = static_cast<float>(o[cAngle]);
    bd.linearVelocity = b2Vec2(static_cast<float>(o[cVx]), static_cast<float>(o[cVy]));
    bd.angularVelocity = static_cast<float>(o[cAngularVelocity]);
    bd.linearDamping = static_cast<float>(o[cLinearDamping]);
    bd.angularDamping = static_cast<float>(o[cAngularDamping]);
    bd.allowSleep = o[cAllowSleep] != 0;
    bd.awake = o[cAwake] != 0;
    bd.bullet = o[cBullet] != 0;
    bd.fixedRotation = o[cFixedRotation] != 0;
    b2Body* body = world_.CreateBody(&bd);

    b2FixtureDef fd;
    fd.friction = static_cast<float>(o[cFriction]);
    fd.restitution = static_cast<float>(o[cRestitution]);
    fd.density = static_cast<float>(o[cDensity]);
    fd.shape = shape.get();
    body->CreateFixture(&fd);
    body->SetActive(o[cActive] != 0);
    b2MassData mass;
    mass.mass = static_cast<float>(o[cMass]);
    mass.center = b2Vec2(static_cast<float>(o[cCenterX]), static_cast<float>(o[cCenterY]));
    mass.I = static_cast<float>(o[cInertia]);
    body->SetMassData(&mass);
    body->SetGravityScale(static_cast<float>(o[cGravityScale]));
    const int uniqueId = static_cast<int>(o[cUniqueId]);
    tags_.push_back({uniqueId, -1});
    body->SetUserData(&tags_.back());
    bodies_.push_back(body);

    if (shapeCode == kBasket) addBasketSensor(bd.position, bd.angle, uniqueId);
  }

  void addBasketSensor(b2Vec2 position, float angle, int basketId) {
    b2BodyDef bd;
    bd.position = position;
    bd.angle = angle;
    bd.type = b2_staticBody;
    b2Body* sensor = world_.CreateBody(&bd);
    b2Vec2 v[4] = {b2Vec2(-3.300f, 2.5f), b2Vec2(-2.465f, -3.465f), b2Vec2(2.465f, -3.465f), b2Vec2(3.300f, 2.5f)};
    b2PolygonShape shape;
    shape.Set(v, 4);
    b2FixtureDef fd;
    fd.shape = &shape;
    fd.isSensor = true;
    fd.filter.categoryBits = kSensorBasket;
    sensor->CreateFixture(&fd);
    tags_.push_back({-1, basketId});
    sensor->SetUserData(&tags_.back());
  }

  static const ObjectTag& tag(b2Body* body) { return *static_cast<const ObjectTag*>(body->GetUserData()); }
  static int idA(b2Contact* c) { return tag(c->GetFixtureA()->GetBody()).uniqueId; }
  static int idB(b2Contact* c) { return tag(c->GetFixtureB()->GetBody()).uniqueId; }

  void emit(int type, int step, int a, int b) {
    emitted_.push_back({static_cast<int>(emitted_.size()), type, step, a, b});
  }

  void detectStartTouching() {
    for (auto it = open_.begin(); it != open_.end();) {
      if (step_ - it->step > kCollisionStepDiff) {
        emit(kStartTouching, it->step, idA(it->contact), idB(it->contact));
        touching_.push_back(*it);
        it = open_.erase(it);
      } else {
        ++it;
      }
    }
  }

  void recordFrame(std::vector<double>& frames) const {
    frames.push_back(step_);
    for (b2Body* b : bodies_) frames.insert(frames.end(), {b->GetPosition().x, b->GetPosition().y, b->GetAngle()});
  }

  std::vector<double> state() const {
    std::vector<double> out;
    out.reserve(bodies_.size() * kOutColumns);
    for (b2Body* b : bodies_) {
      b2MassData m;
      b->GetMassData(&m);
      const b2Vec2 p = b->GetPosition();
      const b2Vec2 v = b->GetLinearVelocity();
      out.insert(out.end(), {p.x, p.y, b->GetAngle(), v.x, v.y, b->GetAngularVelocity(), m.mass, m.center.x,
                             m.center.y, m.I, b->IsAwake() ? 1.0 : 0.0, b->IsActive() ? 1.0 : 0.0});
    }
    return out;
  }

  b2World world_;
  int stepCount_;
  int step_ = 0;
  std::vector<ObjectTag> tags_;  // reserved up front: bodies keep pointers into it
  std::vector<b2Body*> bodies_;
  std::vector<Open> open_;
  std::vector<Open> touching_;
  std::vector<Event> emitted_;
};

// The mass data CRAFT's generator stores for a fresh object of this shape (density 50): the body's
// GetMassData after CreateFixture, as ObjectState::to_json reads it.
std::tuple<double, double, double, double> massData(int shapeCode, int size, float density) {
  b2World world(b2Vec2(0.0f, 0.0f));
  AnyShape shape;
  makeShape(shapeCode, size, shape);
  b2BodyDef bd;
  bd.type = b2_dynamicBody;
  b2Body* body = world.CreateBody(&bd);
  b2FixtureDef fd;
  fd.density = density;
  fd.shape = shape.get();
  body->CreateFixture(&fd);
  b2MassData m;
  body->GetMassData(&m);
  return {m.mass, m.center.x, m.center.y, m.I};
}

// The vertices of a shape in its body's frame (the chain's for a basket), for drawing.
std::vector<double> vertices(int shapeCode, int size) {
  AnyShape shape;
  makeShape(shapeCode, size, shape);
  std::vector<double> out;
  if (shape.isChain) {
    for (int i = 0; i < shape.chain.m_count; ++i) out.insert(out.end(), {shape.chain.m_vertices[i].x, shape.chain.m_vertices[i].y});
  } else {
    for (int i = 0; i < shape.polygon.m_count; ++i) out.insert(out.end(), {shape.polygon.m_vertices[i].x, shape.polygon.m_vertices[i].y});
  }
  return out;
}

Replay::Result simulate(const std::vector<double>& objects, int stepCount, int frameEvery) {
  Replay replay(objects, stepCount);
  return replay.run(frameEvery);
}

}  // namespace

NB_MODULE(_core, m) {
  m.doc() = "CRAFT's 2D simulator replayed from a scene spec (Box2D with 128-vertex polygons)";
  m.attr("IN_COLUMNS") = static_cast<int>(kInColumns);
  m.attr("OUT_COLUMNS") = kOutColumns;
  m.attr("MAX_POLYGON_VERTICES") = static_cast<int>(b2_maxPolygonVertices);
  m.attr("BOX2D_VERSION") = nb::make_tuple(b2_version.major, b2_version.minor, b2_version.revision);
  // The GIL stays held: pybox2d's Box2D reports a failed b2Assert through the Python C API.
  m.def("simulate", &simulate, nb::arg("objects"), nb::arg("step_count"), nb::arg("frame_every") = 0,
        "Replay: events (emission index, type, step, object a, object b) in CRAFT's node order, start and end\n"
        "states (12 columns an object), frames (step, then x, y, angle an object; empty unless frame_every > 0)");
  m.def("mass_data", &massData, nb::arg("shape"), nb::arg("size"), nb::arg("density") = 50.0f);
  m.def("vertices", &vertices, nb::arg("shape"), nb::arg("size"));
}
