// The synthetic city and its street-view renderer: determinism, the street
// graph, nearest_facade, and label images that agree with what is drawn
// (capture code derives occlusion and view openness from them).

#include <QTemporaryDir>
#include <QtTest>

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/synth/city.h"
#include "core/synth/render.h"
#include "core/util/error.h"

using namespace stun;
using namespace stun::synth;

namespace {

constexpr double kHalfPi = 1.5707963267948966;

std::shared_ptr<const City> city_for(uint64_t seed) {
  CityParams p;
  p.seed = seed;
  p.width_m = 600;
  p.height_m = 400;
  return City::generate(p);
}

double heading_of(const StreetSegment& s) { return std::atan2(s.y1 - s.y0, s.x1 - s.x0); }

// A camera on a street's centre line, `frac` along it, looking along it.
Camera along(const StreetSegment& s, double frac, int w = 128, int h = 96) {
  Camera c;
  c.x = s.x0 + frac * (s.x1 - s.x0);
  c.y = s.y0 + frac * (s.y1 - s.y0);
  c.heading = heading_of(s);
  c.width = w;
  c.height = h;
  return c;
}

double fraction(const cv::Mat& labels, std::initializer_list<PixelLabel> which) {
  int n = 0;
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      for (PixelLabel l : which)
        if (labels.at<uint8_t>(r, c) == uint8_t(l)) ++n;
  return double(n) / double(labels.total());
}

bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

// Grey 32 x 24 thumbnail, for comparing places.
cv::Mat thumb(const cv::Mat& bgr) {
  cv::Mat g, t;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  cv::resize(g, t, cv::Size(32, 24), 0, 0, cv::INTER_AREA);
  t.convertTo(t, CV_32F);
  return t;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

class RenderTest : public QObject {
  Q_OBJECT

 private slots:
  void rejects_bad_parameters() {
    CityParams p;
    p.block_min_m = 10;  // smaller than a street
    QVERIFY_THROWS_EXCEPTION(StunError, City::generate(p));
    p = CityParams{};
    p.block_max_m = p.block_min_m - 1;
    QVERIFY_THROWS_EXCEPTION(StunError, City::generate(p));
    const auto city = city_for(1);
    Camera cam = along(city->streets()[0], 0.5);
    cam.width = 0;
    QVERIFY_THROWS_EXCEPTION(StunError, render_view(*city, cam, Conditions{}));
  }

  void streets_lie_inside_the_city() {
    const auto city = city_for(3);
    const CityParams& p = city->params();
    const auto& streets = city->streets();
    QVERIFY(streets.size() >= 8);
    for (const StreetSegment& s : streets) {
      for (double x : {s.x0, s.x1}) QVERIFY(x > 0 && x < p.width_m);
      for (double y : {s.y0, s.y1}) QVERIFY(y > 0 && y < p.height_m);
      QVERIFY(s.x0 == s.x1 || s.y0 == s.y1);  // axis aligned
      const double len = std::hypot(s.x1 - s.x0, s.y1 - s.y0);
      QVERIFY(len >= p.block_min_m - 1);
      QVERIFY(s.width >= p.street_width_m - 1);
      QVERIFY(s.road_width >= 6.0 && s.road_width < s.width - 3.0);
      // The centre line is open ground, never inside a building.
      for (double t = 0; t <= 1.0; t += 0.05)
        QVERIFY(!city->inside_building(s.x0 + t * (s.x1 - s.x0), s.y0 + t * (s.y1 - s.y0)));
    }
  }

  void same_seed_same_pixels() {
    const auto a = city_for(11), b = city_for(11);
    Conditions dusk;
    dusk.sun_elevation = 0.15;
    dusk.light = 0.6;
    dusk.haze = 0.3;
    dusk.season = 0.6;
    std::vector<Transient> tr(1);
    for (size_t i = 0; i < a->streets().size(); i += 5) {
      Camera cam = along(a->streets()[i], 0.4);
      cam.heading += 0.3 * double(i % 7);
      tr[0].x = cam.x + 6 * std::cos(cam.heading);
      tr[0].y = cam.y + 6 * std::sin(cam.heading);
      const RenderOutput ra = render_view(*a, cam, dusk, tr), rb = render_view(*b, cam, dusk, tr);
      QVERIFY(same(ra.image, rb.image));
      QVERIFY(same(ra.labels, rb.labels));
      // And rendering again from the same city gives the same again.
      QVERIFY(same(render_view(*a, cam, dusk, tr).image, ra.image));
    }
  }

  void different_seeds_different_cities() {
    const auto a = city_for(11), b = city_for(12);
    const StreetSegment& s = a->streets()[3];
    Camera cam = along(s, 0.5);
    const RenderOutput ra = render_view(*a, cam, Conditions{});
    const RenderOutput rb = render_view(*b, cam, Conditions{});
    cv::Mat diff;
    cv::absdiff(ra.image, rb.image, diff);
    cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
    QVERIFY(cv::countNonZero(diff > 8) > int(diff.total() / 5));
    bool streets_differ = a->streets().size() != b->streets().size();
    for (size_t i = 0; !streets_differ && i < a->streets().size(); ++i)
      streets_differ =
          a->streets()[i].x0 != b->streets()[i].x0 || a->streets()[i].y0 != b->streets()[i].y0;
    QVERIFY(streets_differ);
  }

  void sky_above_ground_below() {
    const auto city = city_for(5);
    int sky_top = 0, views = 0;
    for (const StreetSegment& s : city->streets()) {
      for (int dir = 0; dir < 2; ++dir) {
        Camera cam = along(s, 0.5);
        cam.heading += dir * 2 * kHalfPi;
        const RenderOutput r = render_view(*city, cam, Conditions{});
        const cv::Mat& L = r.labels;
        ++views;
        sky_top += L.at<uint8_t>(0, L.cols / 2) == uint8_t(PixelLabel::Sky);
        // Down the middle of a street the bottom row is road.
        QCOMPARE(int(L.at<uint8_t>(L.rows - 1, L.cols / 2)), int(PixelLabel::Ground));
        // With no pitch the horizon is the middle row: no sky below it, no
        // ground above it.
        for (int row = 0; row < L.rows; ++row)
          for (int col = 0; col < L.cols; ++col) {
            const uint8_t l = L.at<uint8_t>(row, col);
            if (row >= L.rows / 2) QVERIFY(l != uint8_t(PixelLabel::Sky));
            if (row < L.rows / 2) QVERIFY(l != uint8_t(PixelLabel::Ground));
          }
      }
    }
    QVERIFY2(sky_top >= views * 8 / 10,
             qPrintable(QString("sky at the top in %1 of %2 views").arg(sky_top).arg(views)));
    // Pitching up shows more sky.
    Camera cam = along(city->streets()[0], 0.5);
    const double level = fraction(render_view(*city, cam, Conditions{}).labels, {PixelLabel::Sky});
    cam.pitch = 0.4;
    const double up = fraction(render_view(*city, cam, Conditions{}).labels, {PixelLabel::Sky});
    QVERIFY(up > level + 0.1);
  }

  void nearest_facade_faces_a_wall() {
    const auto city = city_for(7);
    std::vector<double> wall;
    int found = 0, tried = 0, plain = 0;
    for (const StreetSegment& s : city->streets()) {
      for (double side : {kHalfPi, -kHalfPi}) {
        const Camera mid = along(s, 0.35);
        ++tried;
        FacadeView fv;
        if (!city->nearest_facade(mid.x, mid.y, heading_of(s) + side, 30.0, fv)) continue;
        ++found;
        plain += fv.plain;
        QVERIFY(fv.distance >= 1.0 && fv.distance <= 4.0);
        QVERIFY(!city->inside_building(fv.x, fv.y));
        // Inside the street: no further from the centre line than half its width.
        const double off = s.x0 == s.x1 ? std::fabs(fv.x - s.x0) : std::fabs(fv.y - s.y0);
        QVERIFY(off <= 0.5 * s.width);
        // The heading is perpendicular to the facade: a multiple of 90 degrees.
        const double q = fv.heading / kHalfPi;
        QVERIFY(std::fabs(q - std::round(q)) < 1e-9);
        // A building stands right there.
        const double d = fv.distance + 0.3;
        QVERIFY(city->inside_building(fv.x + d * std::cos(fv.heading),
                                      fv.y + d * std::sin(fv.heading)));
        Camera cam;
        cam.x = fv.x;
        cam.y = fv.y;
        cam.heading = fv.heading;
        const RenderOutput r = render_view(*city, cam, Conditions{});
        wall.push_back(fraction(r.labels, {PixelLabel::PlainWall, PixelLabel::DistinctiveFacade}));
      }
    }
    QVERIFY2(found >= tried * 8 / 10, qPrintable(QString("%1 of %2").arg(found).arg(tried)));
    QVERIFY(plain > 0 && plain < found);
    // A camera a few metres from a facade sees mostly wall (trees and street
    // lights on the sidewalk may stand in between).
    QVERIFY2(median(wall) > 0.85, qPrintable(QString::number(median(wall))));
    const auto occluded = std::count_if(wall.begin(), wall.end(), [](double w) { return w < 0.5; });
    QVERIFY2(occluded * 10 <= long(wall.size()),
             qPrintable(QString("%1 of %2 views mostly hidden").arg(occluded).arg(wall.size())));
  }

  void transient_labels_where_it_is() {
    const auto city = city_for(9);
    for (int k = 0; k < 4; ++k) {
      const Camera cam = along(city->streets()[size_t(2 + 5 * k)], 0.5);
      Transient t;
      t.kind = k == 3 ? Transient::Kind::Pedestrian : Transient::Kind(k);
      t.width = k == 3 ? 0.6 : 2.0;
      t.height = k == 3 ? 1.75 : (k == 2 ? 3.0 : 1.6);
      const double d = 7.0;
      t.x = cam.x + d * std::cos(cam.heading);
      t.y = cam.y + d * std::sin(cam.heading);
      t.heading = cam.heading;
      t.colour = 0xC02020;
      const RenderOutput without = render_view(*city, cam, Conditions{});
      const RenderOutput with = render_view(*city, cam, Conditions{}, {t});
      // Its screen rectangle (pinhole, no pitch).
      const double f = 0.5 * cam.width / std::tan(0.5 * cam.hfov);
      const double cx = 0.5 * cam.width, hz = 0.5 * cam.height;
      const int c0 = int(std::floor(cx - f * 0.5 * t.width / d)),
                c1 = int(std::ceil(cx + f * 0.5 * t.width / d));
      const int r0 = int(std::floor(hz - f * (t.height - cam.z) / d)),
                r1 = int(std::ceil(hz + f * cam.z / d));
      int inside = 0;
      for (int row = 0; row < cam.height; ++row) {
        for (int col = 0; col < cam.width; ++col) {
          const bool is_t = with.labels.at<uint8_t>(row, col) == uint8_t(PixelLabel::Transient);
          const bool changed =
              with.image.at<cv::Vec3b>(row, col) != without.image.at<cv::Vec3b>(row, col) ||
              with.labels.at<uint8_t>(row, col) != without.labels.at<uint8_t>(row, col);
          // Only the transient's pixels change, and they are labelled so.
          QCOMPARE(changed, is_t);
          if (is_t) {
            QVERIFY(col >= c0 && col <= c1 && row >= r0 && row <= r1);
            ++inside;
          }
        }
      }
      const int box = (c1 - c0 + 1) * (r1 - r0 + 1);
      QVERIFY2(inside > box / 4,
               qPrintable(QString("kind %1: %2 of %3").arg(k).arg(inside).arg(box)));
      QCOMPARE(fraction(without.labels, {PixelLabel::Transient}), 0.0);
    }
  }

  void nearby_views_look_alike() {
    // Views 5 m apart on one street resemble each other more than views of
    // other streets do: places are recognisable.
    const auto city = city_for(13);
    const auto& streets = city->streets();
    std::vector<double> near, far;
    for (size_t i = 0; i + 1 < streets.size(); i += 2) {
      const StreetSegment& s = streets[i];
      const double len = std::hypot(s.x1 - s.x0, s.y1 - s.y0);
      for (double yaw : {0.0, 0.6, -0.6}) {
        Camera a = along(s, 0.4), b = along(s, 0.4 + 5.0 / len);
        a.heading += yaw;
        b.heading += yaw + 0.1;
        Camera o = along(streets[(i + streets.size() / 2) % streets.size()], 0.4);
        o.heading += yaw;
        const cv::Mat ta = thumb(render_view(*city, a, Conditions{}).image);
        near.push_back(cv::norm(ta, thumb(render_view(*city, b, Conditions{}).image), cv::NORM_L1));
        far.push_back(cv::norm(ta, thumb(render_view(*city, o, Conditions{}).image), cv::NORM_L1));
      }
    }
    int closer = 0;
    for (size_t k = 0; k < near.size(); ++k) closer += near[k] < far[k];
    qInfo("thumbnail L1: 5 m apart %.0f, other streets %.0f; the neighbour is closer in %d of %d",
          median(near), median(far), closer, int(near.size()));
    QVERIFY(median(near) < median(far));
    QVERIFY(closer >= int(near.size()) * 3 / 4);
  }

  void conditions_change_the_picture() {
    const auto city = city_for(15);
    const Camera cam = along(city->streets()[4], 0.5);
    const RenderOutput day = render_view(*city, cam, Conditions{});
    Conditions dusk;
    dusk.sun_elevation = 0.08;
    dusk.light = 0.5;
    dusk.colour_temperature = 0.8;
    const RenderOutput evening = render_view(*city, cam, dusk);
    QVERIFY(cv::mean(evening.image)[0] + cv::mean(evening.image)[1] + cv::mean(evening.image)[2] <
            0.8 * (cv::mean(day.image)[0] + cv::mean(day.image)[1] + cv::mean(day.image)[2]));
    // Same geometry, so the same labels.
    QVERIFY(same(day.labels, evening.labels));
    Conditions hazy;
    hazy.haze = 1.0;
    cv::Mat g0, g1, m, s0, s1;
    cv::cvtColor(day.image, g0, cv::COLOR_BGR2GRAY);
    cv::cvtColor(render_view(*city, cam, hazy).image, g1, cv::COLOR_BGR2GRAY);
    cv::meanStdDev(g0, m, s0);
    cv::meanStdDev(g1, m, s1);
    QVERIFY(s1.at<double>(0) < s0.at<double>(0));  // haze lowers contrast
  }

  void views_show_facade_detail() {
    // Over many views, facades show both distinctive detail and bare wall.
    const auto city = city_for(17);
    double distinctive = 0, plain = 0, objects = 0;
    int n = 0;
    for (size_t i = 0; i < city->streets().size(); i += 3) {
      Camera cam = along(city->streets()[i], 0.5);
      cam.heading += 0.5 * double(i % 5);
      const cv::Mat L = render_view(*city, cam, Conditions{}).labels;
      distinctive += fraction(L, {PixelLabel::DistinctiveFacade});
      plain += fraction(L, {PixelLabel::PlainWall});
      objects += fraction(L, {PixelLabel::StaticObject});
      ++n;
    }
    qInfo("label shares: distinctive %.2f, plain wall %.2f, objects %.2f", distinctive / n,
          plain / n, objects / n);
    QVERIFY(distinctive / n > 0.05);
    QVERIFY(plain / n > 0.05);
    QVERIFY(objects / n > 0.005);
  }
};

QTEST_APPLESS_MAIN(RenderTest)
#include "render_test.moc"
