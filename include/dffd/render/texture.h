// dffd texture: per-vertex colours of a model from calibrated images (`dffd texture`).
//
// For each view (a camera and its image) the model is rendered into a depth buffer of the
// image's size (render.h). A vertex takes a value from the view when
//   - it projects into the image, in front of the camera;
//   - it faces the camera: its normal (render.h's vertex_normals: the triangles' winding,
//     counter-clockwise seen from outside) makes an angle below 90 degrees with the direction to
//     the camera centre;
//   - the pixel nearest to its projection shows the model at the vertex's depth: |depth(vertex) -
//     depth buffer| <= tolerance (default 0.5% of the model's bounding-box diagonal), so that an
//     occluder in front of it, or a surface seen past its silhouette, hides it.
// The value is the image sampled bilinearly at the projection (pixel centres at integer
// coordinates), over those of the four pixels around it that pass the same depth test, their
// weights renormalised: a vertex next to an occluder's silhouette never takes the occluder's
// colour, nor the background's. The colour is the mean of the views' values, each weighted by
// the cosine of its viewing angle (grazing views count least). Grey images give grey values.
// Vertices no view sees get a fallback colour and are counted.
//
// Outside the core, in dffd_render.
#ifndef DFFD_RENDER_TEXTURE_H
#define DFFD_RENDER_TEXTURE_H

#include <cstddef>
#include <cstdint>
#include <vector>

#include "dffd/io/mesh.h"
#include "dffd/io/pnm.h"
#include "dffd/render/render.h"

namespace dffd_render {

struct TextureOptions {
    double depth_tolerance = 0.005;  // as a fraction of the model's bounding-box diagonal
};

class TextureAccumulator {
public:
    TextureAccumulator(const dffd_io::Mesh& model, const TextureOptions& options);
    // Adds one view; the camera's size must be the image's. Returns the vertices that took a
    // value from it.
    size_t add_view(const Camera& cam, const dffd_io::PnmImage& image);
    // 3 bytes per vertex: the mean colour, or `fallback` where no view saw the vertex. Returns
    // the number of such vertices.
    size_t finish(const uint8_t fallback[3], std::vector<uint8_t>& rgb) const;
    bool seen(size_t vertex) const { return weight_[vertex] > 0; }

private:
    const dffd_io::Mesh& model_;
    std::vector<double> normals_, sum_, weight_;
    double tolerance_ = 0;
    Framebuffer fb_;
};

}  // namespace dffd_render

#endif
