// Reading drawn overlays back from a rendered Qt image (console view tests): colour classes of
// the overlay pens and "some pixel near this point has that colour".
#pragma once

#include <QColor>
#include <QImage>
#include <QPointF>
#include <cmath>

namespace triton::test::pixels {

inline bool red(const QColor& c) {
  return c.red() > 200 && c.green() < 110 && c.blue() < 110;
}
inline bool green(const QColor& c) {
  return c.green() > 200 && c.red() < 110 && c.blue() < 110;
}
inline bool blue(const QColor& c) {
  return c.blue() > 200 && c.red() < 110 && c.green() < 150;
}
inline bool yellow(const QColor& c) {
  return c.red() > 200 && c.green() > 160 && c.blue() < 110;
}
inline bool cyan(const QColor& c) {
  return c.blue() > 200 && c.green() > 180 && c.red() < 110;
}
// Any of the overlay colours.
inline bool overlay(const QColor& c) {
  return red(c) || green(c) || blue(c) || yellow(c) || cyan(c);
}

// Some pixel within r (px, a square) of image point c matches `pred`.
template <class Pred>
bool near(const QImage& img, QPointF c, int r, Pred pred) {
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) {
      const int x = static_cast<int>(std::lround(c.x())) + dx;
      const int y = static_cast<int>(std::lround(c.y())) + dy;
      if (img.valid(x, y) && pred(QColor(img.pixel(x, y))))
        return true;
    }
  return false;
}

}  // namespace triton::test::pixels
