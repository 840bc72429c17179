// Box2D's b2Timer (Common/b2Timer.cpp, left out of the build) reads the clock about ten times a step,
// only to fill b2World::GetProfile() and the TOI statistics; neither reaches the simulation. This
// stand-in keeps the interface and reads no clock, which saves that time and changes no result.
#include "Box2D/Common/b2Timer.h"

b2Timer::b2Timer() { Reset(); }

void b2Timer::Reset() {
  m_start_sec = 0;
  m_start_msec = 0;
}

float32 b2Timer::GetMilliseconds() const { return 0.0f; }
