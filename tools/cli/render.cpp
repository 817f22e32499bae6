// dffd render MESH [--points CLOUD] [--camera F | --view V] ... -o OUT.png: a shaded picture of a
// mesh (and of data points), by the project's rasteriser (render.h) and PNG writer (png.h).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/io/image.h"
#include "dffd/io/landmarks.h"
#include "dffd/io/mesh.h"
#include "dffd/io/png.h"
#include "dffd/io/pnm.h"
#include "dffd/render/heatmap.h"
#include "dffd/render/render.h"

namespace dffd_cli {

namespace {

const char* kHelp =
    "usage: dffd render MESH [--points CLOUD [--point-radius R]] [--camera F [--camera-index K] |\n"
    "                   --view front|side|top] [--colors] [--wireframe] [--flat | --unlit] [--size WxH]\n"
    "                   [--no-texture] [--error-to TARGET [--max D]] [--stats] [--json] -o OUT\n"
    "\n"
    "Draws MESH (OBJ/OFF/PLY) with a z-buffer and a headlight (a light at the camera), Gouraud\n"
    "shaded by default, into OUT: an 8-bit RGB PNG (.png) or a binary PPM (.ppm).\n"
    "\n"
    "  --view V          frame the mesh's bounding box from one side (default front); the names\n"
    "                    are for the bundled head, which faces -x with +y up: front looks along +x,\n"
    "                    side along -z (the head's left), top down -y with -x up\n"
    "  --camera F        a cameras file (12 numbers per line: a 3x4 projection matrix, row-major,\n"
    "                    as for 'dffd fit --cameras'; pixel centres at integer coordinates)\n"
    "  --camera-index K  the camera of F to use (0-based line among its cameras; default 0)\n"
    "  --size WxH        image size in pixels (default 800x600)\n"
    "  --points CLOUD    data points (xyz, or a mesh's vertices) drawn as red dots, hidden where\n"
    "                    the surface is nearer than them by over 1% of the mesh's size\n"
    "  --point-radius R  the dots' radius in pixels (default 1.5)\n"
    "  --colors          per-vertex colours of a PLY MESH (red, green, blue vertex properties)\n"
    "  --no-texture      an OBJ MESH with texture coordinates (vt) and a material with a map_Kd\n"
    "                    image (PNG, JPEG, PPM/PGM) in its mtllib is drawn with that texture by\n"
    "                    default; this draws it plain\n"
    "  --error-to TARGET a heatmap: each vertex coloured by its distance to TARGET's surface (a\n"
    "                    mesh) on the fixed scale of 'dffd compare --colors', lit softly (ambient\n"
    "                    0.6), with a colour bar and its numbers at the right\n"
    "  --max D           the scale's top (default 1% of TARGET's bounding-box diagonal)\n"
    "  --wireframe       the triangles' edges on top, about one pixel wide, hidden where occluded\n"
    "  --flat            one shade per triangle instead of Gouraud shading\n"
    "  --unlit           no lighting: the colours as they are\n"
    "  --stats           'render: size=WxH triangles=.. pixels=.. points_drawn=.. time_s=..' on stderr\n"
    "  --json            the --stats figures as one JSON object on standard output\n";

// "800x600" -> 800, 600.
bool parse_size(const std::string& s, uint32_t& w, uint32_t& h) {
    const size_t x = s.find('x');
    return x != std::string::npos && parse_u32(s.substr(0, x), w) && parse_u32(s.substr(x + 1), h) && w > 0 && h > 0 &&
           w <= dffd_render::kRenderMaxSide && h <= dffd_render::kRenderMaxSide &&
           (uint64_t)w * h <= dffd_render::kRenderMaxPixels;
}

bool ends_with(const std::string& s, const char* ext) {
    const std::string e(ext);
    if (s.size() < e.size()) return false;
    for (size_t i = 0; i < e.size(); ++i) {
        char c = s[s.size() - e.size() + i];
        if (c >= 'A' && c <= 'Z') c = (char)(c - 'A' + 'a');
        if (c != e[i]) return false;
    }
    return true;
}

}  // namespace

int cmd_render(int argc, char** argv) {
    const char* cmd = "render";
    Args args;
    if (const int rc =
            parse_command(cmd, kHelp, argc, argv,
                          {"-o", "--points", "--point-radius", "--camera", "--camera-index", "--view", "--size", "--error-to",
                           "--max"},
                          {"--colors", "--wireframe", "--flat", "--unlit", "--stats", "--no-texture", "--json"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
    if (args.positional.size() != 1 || !args.has("-o"))
        return fail(cmd, kExitUsage, std::string("expected MESH -o OUT.png\n") + kHelp);
    if (args.has("--camera") && args.has("--view"))
        return fail(cmd, kExitUsage, "--camera and --view exclude each other");
    if (args.has("--camera-index") && !args.has("--camera"))
        return fail(cmd, kExitUsage, "--camera-index needs --camera");
    if (args.has("--flat") && args.has("--unlit"))
        return fail(cmd, kExitUsage, "--flat and --unlit exclude each other");
    const bool heat = args.has("--error-to");
    if (heat && args.has("--colors")) return fail(cmd, kExitUsage, "--error-to and --colors exclude each other");
    if (args.has("--max") && !heat) return fail(cmd, kExitUsage, "--max needs --error-to");
    uint32_t width = 800, height = 600;
    if (args.has("--size") && !parse_size(args.get("--size"), width, height))
        return fail(cmd, kExitUsage, "--size must be WxH, e.g. 800x600 (each 1..16384, at most 2^26 pixels)");
    dffd_render::View view = dffd_render::View::Front;
    if (args.has("--view") && !dffd_render::parse_view(args.get("--view"), view))
        return fail(cmd, kExitUsage, "--view must be front, side or top");
    uint32_t camera_index = 0;
    if (args.has("--camera-index") && !parse_u32(args.get("--camera-index"), camera_index))
        return fail(cmd, kExitUsage, "--camera-index must be an integer >= 0");
    double radius = 1.5;
    if (args.has("--point-radius") &&
        (!parse_double(args.get("--point-radius"), radius) || !(radius > 0) || radius > 100))
        return fail(cmd, kExitUsage, "--point-radius must be a number in (0, 100]");
    if (args.has("--point-radius") && !args.has("--points"))
        return fail(cmd, kExitUsage, "--point-radius needs --points");
    const std::string out_path = args.get("-o");
    const bool png = ends_with(out_path, ".png");
    if (!png && !ends_with(out_path, ".ppm"))
        return fail(cmd, kExitUsage, out_path + ": output must end in .png or .ppm");
    if (const int rc = check_output(cmd, "-o", out_path); rc != kExitOk) return rc;

    const double t0 = now_seconds();
    const std::string mesh_path = args.positional[0];
    dffd_io::Mesh mesh, points;
    dffd_io::ReadOptions read_options;
    read_options.vertex_colors = args.has("--colors");
    const dffd_io::MeshFormat* mesh_format = dffd_io::mesh_format_for(mesh_path);
    read_options.keep_source = !args.has("--no-texture") && !heat && mesh_format && std::string(mesh_format->name) == "OBJ";
    if (!dffd_io::read_mesh(mesh_path, mesh, err, read_options)) return fail(cmd, kExitInput, err);
    // The OBJ's texture maps, when it has them.
    dffd_io::ObjTexture objtex;
    std::vector<dffd_render::TextureImage> tex_images;
    dffd_render::TextureMapping mapping;
    if (read_options.keep_source) {
        if (!dffd_io::obj_texture(mesh, mesh_path, objtex, err)) return fail(cmd, kExitInput, err);
        for (const std::string& map : objtex.maps) {
            dffd_io::PnmImage img;
            if (!dffd_io::read_image(map, img, err)) return fail(cmd, kExitInput, err + " (a texture of " + mesh_path + ")");
            dffd_render::TextureImage t;
            t.width = img.width;
            t.height = img.height;
            t.rgb.resize(3 * (size_t)img.width * img.height);
            for (size_t p = 0; p < (size_t)img.width * img.height; ++p)
                for (uint32_t c = 0; c < 3; ++c) {
                    const uint32_t sc = img.channels == 3 ? c : 0;
                    t.rgb[3 * p + c] = (uint8_t)((img.samples[p * img.channels + sc] * 255u + img.maxval / 2) / img.maxval);
                }
            tex_images.push_back(std::move(t));
        }
        mapping.corner_uv = objtex.uv.data();
        mapping.triangle_image = objtex.material.data();
        mapping.images = tex_images.data();
        mapping.n_images = tex_images.size();
    }
    std::vector<uint8_t>& colors = mesh.attributes.rgb;
    if (args.has("--colors")) {
        const dffd_io::MeshFormat* format = dffd_io::mesh_format_for(mesh_path);
        if (!format || !format->vertex_colors)
            return fail(cmd, kExitInput,
                        mesh_path + ": --colors needs a PLY mesh with red, green, blue vertex properties");
        if (colors.empty())
            return fail(cmd, kExitInput,
                        mesh_path + ": has no per-vertex colours (red, green, blue vertex properties)");
    }
    if (args.has("--points") && !dffd_io::read_points(args.get("--points"), points, err))
        return fail(cmd, kExitInput, err);
    // The heatmap: the colours of the vertices' distances to TARGET.
    double heat_max = 0, heat_worst = 0;
    if (heat) {
        dffd_io::Mesh target;
        if (!dffd_io::read_mesh(args.get("--error-to"), target, err)) return fail(cmd, kExitInput, err);
        if (!heat_scale(args, target.xyz, heat_max, err)) return fail(cmd, kExitUsage, err);
        std::vector<double> dist;
        if (const int rc = surface_distances(cmd, mesh_path, mesh.xyz, args.get("--error-to"), target, dist);
            rc != kExitOk)
            return rc;
        colors.resize(mesh.xyz.size());
        for (size_t i = 0; i < dist.size(); ++i) {
            dffd_render::heat_colour(dist[i], heat_max, &colors[3 * i]);
            heat_worst = std::fmax(heat_worst, dist[i]);
        }
    }

    double lo[3], hi[3];
    for (int k = 0; k < 3; ++k) lo[k] = hi[k] = mesh.xyz[(size_t)k];
    for (size_t i = 0; i < mesh.xyz.size(); i += 3)
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::fmin(lo[k], mesh.xyz[i + (size_t)k]);
            hi[k] = std::fmax(hi[k], mesh.xyz[i + (size_t)k]);
        }
    const double diag = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                                  (hi[2] - lo[2]) * (hi[2] - lo[2]));
    if (!std::isfinite(diag))
        return fail(cmd, kExitInput, mesh_path + ": the coordinates are too large to frame (the box's size overflows)");

    dffd_render::Camera cam;
    if (args.has("--camera")) {
        const std::string cam_path = args.get("--camera");
        std::vector<double> cameras;
        if (!dffd_io::read_cameras(cam_path, cameras, err)) return fail(cmd, kExitInput, err);
        const size_t n_cams = cameras.size() / 12;
        if (camera_index >= n_cams)
            return fail(cmd, kExitInput,
                        cam_path + ": has " + std::to_string(n_cams) + (n_cams == 1 ? " camera" : " cameras") +
                            ", --camera-index is " + std::to_string(camera_index));
        if (!dffd_render::make_camera(cameras.data() + 12 * (size_t)camera_index, width, height, cam, err))
            return fail(cmd, kExitInput, cam_path + ": camera " + std::to_string(camera_index) + ": " + err);
    } else {
        cam = dffd_render::view_camera(view, lo, hi, width, height);
    }

    dffd_render::RenderStyle style;
    style.shading = args.has("--flat")    ? dffd_render::Shading::Flat
                    : args.has("--unlit") ? dffd_render::Shading::Unlit
                                          : dffd_render::Shading::Gouraud;
    style.wireframe = args.has("--wireframe");
    if (!tex_images.empty()) style.texture = &mapping;
    if (heat) style.ambient = 0.6;
    static const uint8_t kBackground[3] = {40, 44, 52}, kPoint[3] = {235, 50, 35};
    dffd_render::Framebuffer fb;
    fb.reset(width, height, true, kBackground);
    dffd_render::draw_mesh(cam, mesh.xyz.data(), mesh.vertex_count(), mesh.tri.data(), mesh.triangle_count(),
                       colors.empty() ? nullptr : colors.data(), style, fb);
    size_t covered = 0;
    for (float q : fb.inv_depth) covered += q > 0;
    if (covered == 0)
        std::fprintf(stderr, "dffd render: %s: no triangle is in view of the camera (the image is background only)\n",
                     mesh_path.c_str());
    size_t drawn = 0;
    if (!points.xyz.empty())
        drawn = dffd_render::draw_points(cam, points.xyz.data(), points.vertex_count(), radius, 0.01 * diag, kPoint, fb);
    if (heat) dffd_render::draw_colour_bar(fb, heat_max, 5, "distance");
    const bool ok = png ? dffd_io::write_png(out_path, width, height, fb.rgb.data(), err)
                        : dffd_io::write_pnm(out_path, width, height, 3, fb.rgb.data(), err);
    if (!ok) return fail(cmd, kExitOutput, err);
    if (args.has("--stats") || args.has("--json")) {
        Stats st("render");
        st.add_string("size", std::to_string(width) + "x" + std::to_string(height));
        st.add("triangles", (uint64_t)mesh.triangle_count());
        st.add("pixels", (uint64_t)covered);
        st.add("points", (uint64_t)points.vertex_count());
        st.add("points_drawn", (uint64_t)drawn);
        st.add("textures", (uint64_t)tex_images.size());
        if (heat) {
            st.add("error_max", heat_worst);
            st.add("scale_max", heat_max);
        }
        st.add("time_s", now_seconds() - t0, "%.6f");
        st.print(args.has("--json"), stderr);
    }
    return kExitOk;
}

}  // namespace dffd_cli
