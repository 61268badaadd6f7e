#include "servosila_engineer/kinematics/collision.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

namespace servosila_engineer
{
namespace kinematics
{
namespace
{
/// A primitive's core in the common frame: a point, a segment (c +- axis * half) or
/// a box (c, the axes as R's columns, half extents h); the radius is kept apart.
struct Core
{
  enum Kind
  {
    kPoint,
    kSegment,
    kBox
  } kind = kPoint;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d h = Eigen::Vector3d::Zero();
  double radius = 0.0;
};

Core coreOf(const Primitive& p, const Eigen::Isometry3d& pose)
{
  Core c;
  c.c = pose.translation();
  c.R = pose.linear();
  switch (p.type)
  {
    case Primitive::Type::kSphere:
      c.kind = Core::kPoint;
      c.radius = p.radius;
      break;
    case Primitive::Type::kCapsule:
      c.kind = Core::kSegment;
      c.h = Eigen::Vector3d(0.0, 0.0, p.half_length);
      c.radius = p.radius;
      break;
    case Primitive::Type::kBox:
      c.kind = Core::kBox;
      c.h = p.half_extents;
      break;
  }
  return c;
}

struct Segment
{
  Eigen::Vector3d a, b;
};

/// The core's corners: 1 (point), 2 (segment) or 8 (box).
int vertices(const Core& k, std::array<Eigen::Vector3d, 8>* v)
{
  if (k.kind == Core::kPoint)
  {
    (*v)[0] = k.c;
    return 1;
  }
  if (k.kind == Core::kSegment)
  {
    (*v)[0] = k.c - k.R.col(2) * k.h.z();
    (*v)[1] = k.c + k.R.col(2) * k.h.z();
    return 2;
  }
  for (int i = 0; i < 8; ++i)
  {
    const Eigen::Vector3d s((i & 1) ? 1.0 : -1.0, (i & 2) ? 1.0 : -1.0, (i & 4) ? 1.0 : -1.0);
    (*v)[static_cast<std::size_t>(i)] = k.c + k.R * s.cwiseProduct(k.h);
  }
  return 8;
}

/// The core's edges: none (point), 1 (segment) or 12 (box).
int edges(const Core& k, const std::array<Eigen::Vector3d, 8>& v, std::array<Segment, 12>* e)
{
  if (k.kind == Core::kPoint)
    return 0;
  if (k.kind == Core::kSegment)
  {
    (*e)[0] = {v[0], v[1]};
    return 1;
  }
  int n = 0;
  for (int i = 0; i < 8; ++i)
    for (int bit : {1, 2, 4})
      if (!(i & bit))
        (*e)[static_cast<std::size_t>(n++)] = {v[static_cast<std::size_t>(i)], v[static_cast<std::size_t>(i | bit)]};
  return n;
}

/// The directions a separating axis is built from: a box's three axes, a segment's one.
int directions(const Core& k, std::array<Eigen::Vector3d, 3>* d)
{
  if (k.kind == Core::kPoint)
    return 0;
  if (k.kind == Core::kSegment)
  {
    (*d)[0] = k.R.col(2);
    return 1;
  }
  for (int i = 0; i < 3; ++i)
    (*d)[static_cast<std::size_t>(i)] = k.R.col(i);
  return 3;
}

Eigen::Vector3d closestOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b)
{
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0.0)
    return a;
  return a + ab * std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
}

/// The closest points of segments p1q1 and p2q2 (Ericson, Real-Time Collision
/// Detection, 5.1.9, with degenerate segments).
void closestSegmentSegment(const Segment& s1, const Segment& s2, Eigen::Vector3d* c1, Eigen::Vector3d* c2)
{
  const Eigen::Vector3d d1 = s1.b - s1.a, d2 = s2.b - s2.a, r = s1.a - s2.a;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kEps = 1e-18;
  double s = 0.0, t = 0.0;
  if (a <= kEps && e <= kEps)
  {
    *c1 = s1.a;
    *c2 = s2.a;
    return;
  }
  if (a <= kEps)
  {
    t = std::clamp(f / e, 0.0, 1.0);
  }
  else
  {
    const double c = d1.dot(r);
    if (e <= kEps)
    {
      s = std::clamp(-c / a, 0.0, 1.0);
    }
    else
    {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kEps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0)
      {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      }
      else if (t > 1.0)
      {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  *c1 = s1.a + d1 * s;
  *c2 = s2.a + d2 * t;
}

/// The point of a core nearest to p.
Eigen::Vector3d closestOnCore(const Core& k, const Eigen::Vector3d& p)
{
  if (k.kind == Core::kPoint)
    return k.c;
  if (k.kind == Core::kSegment)
    return closestOnSegment(p, k.c - k.R.col(2) * k.h.z(), k.c + k.R.col(2) * k.h.z());
  const Eigen::Vector3d local = k.R.transpose() * (p - k.c);
  return k.c + k.R * local.cwiseMax(-k.h).cwiseMin(k.h);
}

/// Whether segment s meets box k (slab clipping in the box's frame).
bool segmentMeetsBox(const Segment& s, const Core& k)
{
  const Eigen::Vector3d a = k.R.transpose() * (s.a - k.c), d = k.R.transpose() * (s.b - s.a);
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 3; ++i)
  {
    if (std::fabs(d[i]) < 1e-15)
    {
      if (a[i] < -k.h[i] || a[i] > k.h[i])
        return false;
      continue;
    }
    double lo = (-k.h[i] - a[i]) / d[i], hi = (k.h[i] - a[i]) / d[i];
    if (lo > hi)
      std::swap(lo, hi);
    t0 = std::max(t0, lo);
    t1 = std::min(t1, hi);
    if (t0 > t1)
      return false;
  }
  return true;
}

/// A core's extent along unit axis n: [lo, hi].
void project(const Core& k, const Eigen::Vector3d& n, double* lo, double* hi)
{
  const double c = n.dot(k.c);
  const double r = std::fabs(n.dot(k.R.col(0))) * k.h.x() + std::fabs(n.dot(k.R.col(1))) * k.h.y() +
                   std::fabs(n.dot(k.R.col(2))) * k.h.z();
  *lo = c - r;
  *hi = c + r;
}

/// Overlapping cores (one of them a box): the smallest overlap along the separating
/// axis candidates (faces, and crossed directions), the penetration's estimate (exact
/// for a point in a box and for two boxes).
double penetration(const Core& a, const Core& b, Eigen::Vector3d* axis_out, double* face_out)
{
  std::array<Eigen::Vector3d, 3> da, db;
  const int na = directions(a, &da), nb = directions(b, &db);
  double depth = std::numeric_limits<double>::infinity();
  auto axis = [&](const Eigen::Vector3d& n)
  {
    const double len = n.norm();
    if (len < 1e-9)
      return;
    const Eigen::Vector3d u = n / len;
    double alo = 0, ahi = 0, blo = 0, bhi = 0;
    project(a, u, &alo, &ahi);
    project(b, u, &blo, &bhi);
    // a pushed into b's far (hi) side along u, or into its near side.
    const double into_hi = bhi - alo, into_lo = ahi - blo;
    if (std::min(into_hi, into_lo) < depth)
    {
      depth = std::min(into_hi, into_lo);
      *axis_out = into_hi < into_lo ? u : Eigen::Vector3d(-u);
      *face_out = into_hi < into_lo ? bhi : -blo;
    }
  };
  if (a.kind == Core::kBox)
    for (int i = 0; i < na; ++i)
      axis(da[static_cast<std::size_t>(i)]);
  if (b.kind == Core::kBox)
    for (int i = 0; i < nb; ++i)
      axis(db[static_cast<std::size_t>(i)]);
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nb; ++j)
      axis(da[static_cast<std::size_t>(i)].cross(db[static_cast<std::size_t>(j)]));
  return std::isfinite(depth) ? std::max(0.0, depth) : 0.0;
}

/// The nearest pairs of points found so far; ties (within 1e-9 m) are averaged, so
/// that two faces in contact report the middle of the contact, not a corner.
class Nearest
{
public:
  /// ties: false for edge pairs, whose parallel ties are biased towards the edges'
  /// ends; two faces in contact have their corners tie anyway.
  void offer(const Eigen::Vector3d& pa, const Eigen::Vector3d& pb, bool ties = true)
  {
    const double d = (pa - pb).norm();
    if (d < best_ - 1e-9)
    {
      best_ = d;
      sum_a_ = pa;
      sum_b_ = pb;
      n_ = 1;
    }
    else if (ties && d <= best_ + 1e-9)
    {
      sum_a_ += pa;
      sum_b_ += pb;
      ++n_;
    }
  }
  Distance result() const
  {
    Distance r;
    r.distance = best_;
    r.point_a = sum_a_ / n_;
    r.point_b = sum_b_ / n_;
    return r;
  }

private:
  double best_ = std::numeric_limits<double>::infinity();
  Eigen::Vector3d sum_a_ = Eigen::Vector3d::Zero(), sum_b_ = Eigen::Vector3d::Zero();
  int n_ = 0;
};

/// Whether two cores, one of them a box, overlap: an edge (or the point) of one meets
/// the other box. Two convex solids meet iff an edge of one meets the other solid, or
/// one holds the other whole (whose edges then meet it too).
bool coresOverlap(const Core& a, const std::array<Eigen::Vector3d, 8>& va, const std::array<Segment, 12>& ea, int nea,
                  const Core& b, const std::array<Eigen::Vector3d, 8>& vb, const std::array<Segment, 12>& eb, int neb)
{
  auto meets = [](const Core& box, const std::array<Eigen::Vector3d, 8>& v, const std::array<Segment, 12>& e, int ne)
  {
    if (ne == 0)
      return segmentMeetsBox({v[0], v[0]}, box);
    for (int i = 0; i < ne; ++i)
      if (segmentMeetsBox(e[static_cast<std::size_t>(i)], box))
        return true;
    return false;
  };
  return (b.kind == Core::kBox && meets(b, va, ea, nea)) || (a.kind == Core::kBox && meets(a, vb, eb, neb));
}

/// The cores' distance (their radii not yet taken off): exact when apart, minus the
/// penetration estimate when they overlap.
Distance coreDistance(const Core& a, const Core& b)
{
  std::array<Eigen::Vector3d, 8> va, vb;
  std::array<Segment, 12> ea, eb;
  const int nva = vertices(a, &va), nvb = vertices(b, &vb);
  const int nea = edges(a, va, &ea), neb = edges(b, vb, &eb);
  if (a.kind != Core::kBox && b.kind != Core::kBox)
  {
    Distance d;
    const Segment sa = nea ? ea[0] : Segment{va[0], va[0]};
    const Segment sb = neb ? eb[0] : Segment{vb[0], vb[0]};
    closestSegmentSegment(sa, sb, &d.point_a, &d.point_b);
    d.distance = (d.point_a - d.point_b).norm();
    return d;
  }
  if (coresOverlap(a, va, ea, nea, b, vb, eb, neb))
  {
    // The witness on b: a's centre carried along the axis of least overlap onto the
    // face of b it went in through (the table's top for a gripper pushed down into it).
    Distance d;
    Eigen::Vector3d u = Eigen::Vector3d::UnitZ();
    double face = 0.0;
    d.distance = -penetration(a, b, &u, &face);
    d.point_b = closestOnCore(b, a.c + u * (face - u.dot(a.c)));
    d.point_a = closestOnCore(a, d.point_b);
    return d;
  }
  // Apart: the nearest features are a corner of one and the other solid, or two edges.
  Nearest n;
  for (int i = 0; i < nva; ++i)
    n.offer(va[static_cast<std::size_t>(i)], closestOnCore(b, va[static_cast<std::size_t>(i)]));
  for (int i = 0; i < nvb; ++i)
    n.offer(closestOnCore(a, vb[static_cast<std::size_t>(i)]), vb[static_cast<std::size_t>(i)]);
  for (int i = 0; i < nea; ++i)
    for (int j = 0; j < neb; ++j)
    {
      Eigen::Vector3d pa, pb;
      closestSegmentSegment(ea[static_cast<std::size_t>(i)], eb[static_cast<std::size_t>(j)], &pa, &pb);
      n.offer(pa, pb, false);
    }
  return n.result();
}

std::string mm(double m)
{
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", m);
  return b;
}
}  // namespace

std::string metres(double m)
{
  if (std::fabs(m) < 0.005)
    m = 0.0;  // no "-0.00"
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", m);
  return b;
}

Primitive Primitive::sphere(double r)
{
  Primitive p;
  p.type = Type::kSphere;
  p.radius = r;
  return p;
}

Primitive Primitive::capsule(double r, double length)
{
  Primitive p;
  p.type = Type::kCapsule;
  p.radius = r;
  p.half_length = length / 2.0;
  return p;
}

Primitive Primitive::box(const Eigen::Vector3d& size)
{
  Primitive p;
  p.type = Type::kBox;
  p.half_extents = size / 2.0;
  return p;
}

double Primitive::boundingRadius() const
{
  switch (type)
  {
    case Type::kSphere:
      return radius;
    case Type::kCapsule:
      return radius + half_length;
    case Type::kBox:
      break;
  }
  return half_extents.norm();
}

std::string Primitive::describe() const
{
  switch (type)
  {
    case Type::kSphere:
      return "sphere r " + mm(radius);
    case Type::kCapsule:
      return "capsule r " + mm(radius) + " length " + mm(2.0 * half_length);
    case Type::kBox:
      break;
  }
  return "box " + mm(2.0 * half_extents.x()) + " x " + mm(2.0 * half_extents.y()) + " x " + mm(2.0 * half_extents.z());
}

Distance distance(const Primitive& a, const Eigen::Isometry3d& pa, const Primitive& b, const Eigen::Isometry3d& pb)
{
  const Core ca = coreOf(a, pa), cb = coreOf(b, pb);
  Distance d = coreDistance(ca, cb);
  if (d.distance > 1e-12)
  {
    // Grow each core by its radius along the line between the nearest points.
    const Eigen::Vector3d n = (d.point_b - d.point_a) / d.distance;
    d.point_a += n * ca.radius;
    d.point_b -= n * cb.radius;
  }
  d.distance -= ca.radius + cb.radius;
  return d;
}

Distance distanceToGround(const Primitive& a, const Eigen::Isometry3d& pa, double height)
{
  const Core k = coreOf(a, pa);
  std::array<Eigen::Vector3d, 8> v;
  const int nv = vertices(k, &v);
  double low = std::numeric_limits<double>::infinity();
  for (int i = 0; i < nv; ++i)
    low = std::min(low, v[static_cast<std::size_t>(i)].z());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int i = 0; i < nv; ++i)
    if (v[static_cast<std::size_t>(i)].z() <= low + 1e-9)
    {
      sum += v[static_cast<std::size_t>(i)];
      ++n;
    }
  Distance d;
  d.point_a = sum / n - Eigen::Vector3d(0.0, 0.0, k.radius);
  d.point_b = Eigen::Vector3d(d.point_a.x(), d.point_a.y(), height);
  d.distance = d.point_a.z() - height;
  return d;
}

}  // namespace kinematics
}  // namespace servosila_engineer
