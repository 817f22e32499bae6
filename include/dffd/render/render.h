// dffd software rendering: cameras, a z-buffered triangle rasteriser with headlight shading, and
// data points drawn as depth-tested dots. Used by `dffd render` (pictures of a fit) and `dffd
// texture` (its depth buffers decide which vertices a camera sees).
//
// Conventions (the README's, shared with the cameras of `dffd fit --cameras`):
//   - A camera is a 3x4 projection matrix P taking (X, 1) to (u w, v w, w): pixel (u, v), u to
//     the right, v down. Pixel (x, y), column x and row y from the top-left, has its centre at
//     (u, v) = (x, y), the convention of calibration tools; it covers [x - 1/2, x + 1/2) x
//     [y - 1/2, y + 1/2).
//   - Fill convention: a triangle covers the pixels whose centres lie inside it; a centre exactly
//     on an edge belongs to the triangle that lies to its right, or below it for a horizontal
//     edge (the "top-left" rule of Direct3D and OpenGL implementations, v pointing down).
//     Equivalently: centre c is covered when c + (e, e^2) is strictly inside for every small
//     enough e > 0. Triangles sharing an edge then cover each pixel centre once, with no gaps.
//     Vertices are first snapped to 1/256 pixel, where the coverage is computed exactly in
//     integers.
//   - Depth is the distance along the viewing axis (P normalised so that w is it, in the model's
//     units); the z-buffer keeps 1/depth per pixel, the nearest surface wins, and a tie keeps
//     what was drawn first. Colours and shading are interpolated perspective-correctly.
//   - Triangles are drawn from both sides (no culling); the headlight lights both sides alike.
//
// Outside the core (namespace dffd_render, the dffd::render library); it allocates freely.
#ifndef DFFD_RENDER_RENDER_H
#define DFFD_RENDER_RENDER_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace dffd_render {

// Largest image side and pixel count a render accepts.
constexpr uint32_t kRenderMaxSide = 16384;
constexpr uint64_t kRenderMaxPixels = 1ull << 26;

struct Camera {
    double P[12] = {};      // row-major; scaled so that the third coordinate of P (X, 1) is X's depth
    double centre[3] = {};  // the camera centre (the headlight)
    uint32_t width = 0, height = 0;
};

// A camera from a projection matrix as read from a cameras file (any scale and sign): false with
// err when its left 3x3 is singular or an entry is not finite, or the size is beyond the limits.
bool make_camera(const double P[12], uint32_t width, uint32_t height, Camera& out, std::string& err);

// The three views of `dffd render --view`, named for the bundled head (data/head_cgal.obj),
// which faces -x with +y up: front looks at the face, along +x with +y up (image right = +z, the
// head's left); side looks at the head's left side, along -z with +y up (the face to the image's
// left); top looks down -y with -x (the face) up. Each is a right-handed camera frame.
enum class View { Front, Side, Top };
bool parse_view(const std::string& name, View& out);
// A perspective camera (30 degree vertical field of view, square pixels) that frames the box
// lo..hi seen from the view's side, with a margin of about 8%.
Camera view_camera(View view, const double lo[3], const double hi[3], uint32_t width, uint32_t height);

// Pixel coordinates and depth of X; false when X is not in front of the camera (depth <= 0).
bool project(const Camera& cam, const double X[3], double& u, double& v, double& depth);

// Area-weighted vertex normals (3 per vertex, unit length, or zero where no triangle has area).
// Triangles counter-clockwise seen from outside give outward normals.
void vertex_normals(const double* xyz, size_t n_vertices, const uint32_t* tri, size_t n_triangles,
                    std::vector<double>& normals);

struct Framebuffer {
    uint32_t width = 0, height = 0;
    std::vector<float> inv_depth;  // 1 / depth of the nearest surface drawn; 0 where none
    std::vector<uint8_t> rgb;      // 3 per pixel, rows top to bottom; empty for a depth-only buffer
    // Clears to "nothing drawn" (and to the background colour when `colour`).
    void reset(uint32_t w, uint32_t h, bool colour, const uint8_t background[3]);
};

enum class Shading {
    Gouraud,  // headlight intensity at the vertices, interpolated
    Flat,     // one intensity per triangle, from its own normal
    Unlit,    // the colours as they are
};

// An 8-bit RGB image for texture mapping: rows top to bottom, 3 bytes per pixel.
struct TextureImage {
    uint32_t width = 0, height = 0;
    std::vector<uint8_t> rgb;
};

// Texture mapping for draw_mesh: per triangle corner a texture coordinate (u, v) in the OBJ
// convention (u to the right, v up, the image spanning [0, 1] x [0, 1], repeated outside), and per
// triangle the image it samples. A triangle with no image, or a corner's u or v not finite, takes
// its vertex colours. The sample is bilinear between texel centres (texel (i, j) at u = (i + 1/2)
// / width, v = 1 - (j + 1/2) / height), interpolated perspective-correctly, then shaded as a
// vertex colour is.
struct TextureMapping {
    const double* corner_uv = nullptr;      // 6 per triangle
    const int32_t* triangle_image = nullptr;  // per triangle: index into images, or -1
    const TextureImage* images = nullptr;
    size_t n_images = 0;
};

struct RenderStyle {
    Shading shading = Shading::Gouraud;
    const TextureMapping* texture = nullptr;  // null: no texture
    bool wireframe = false;             // edges drawn about 1 pixel wide, darkened, hidden where occluded
    double ambient = 0.25;              // intensity = ambient + (1 - ambient) |cos(normal, to the camera)|
    uint8_t base[3] = {205, 200, 190};  // the surface colour when no per-vertex colours are given
};

// Draws the triangles into fb (same size as cam), depth-tested against what fb holds. `colors`:
// 3 bytes (R, G, B) per vertex, or null for style.base. A depth-only fb (empty rgb) gets depths
// only. Triangles with an index out of range are skipped (callers validate meshes first).
void draw_mesh(const Camera& cam, const double* xyz, size_t n_vertices, const uint32_t* tri, size_t n_triangles,
               const uint8_t* colors, const RenderStyle& style, Framebuffer& fb);

// Draws each point as a dot of the given radius (pixels) around its projection, over the pixels
// where no surface is nearer than the point's depth minus `tolerance` (model units): points on
// or just behind the surface show, points behind the model do not. Returns the points drawn.
size_t draw_points(const Camera& cam, const double* xyz, size_t n_points, double radius, double tolerance,
                   const uint8_t color[3], Framebuffer& fb);

}  // namespace dffd_render

#endif
