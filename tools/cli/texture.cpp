// dffd texture MODEL --images LIST --cameras F -o TEXTURED.ply: per-vertex colours from
// calibrated images (texture.h).
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "dffd/io/image.h"
#include "dffd/io/image_list.h"
#include "dffd/io/landmarks.h"
#include "dffd/io/mesh.h"
#include "dffd/io/pnm.h"
#include "dffd/render/render.h"
#include "dffd/render/texture.h"

namespace dffd_cli {

namespace {

const char* kHelp =
    "usage: dffd texture MODEL --images LIST --cameras F -o TEXTURED.ply [--fallback R,G,B]\n"
    "                    [--depth-tolerance T] [--ascii] [--verbose]\n"
    "\n"
    "Colours each vertex of MODEL (OBJ/OFF/PLY) by the mean, over the images that see it, of the\n"
    "image at its projection (bilinear). An image sees a vertex when the vertex faces its camera\n"
    "and the model rendered in that camera shows the vertex's depth there (no occluder in front).\n"
    "TEXTURED.ply has MODEL's vertices and faces with uchar red, green, blue per vertex.\n"
    "\n"
    "  --images LIST        one image path per line (PNG, JPEG, or PGM/PPM: P2, P3, P5, P6; 8 or\n"
    "                       16 bits; the format by content), relative to LIST's directory; '#'\n"
    "                       comments and blank lines skipped\n"
    "  --cameras F          one 3x4 projection matrix per line (12 numbers, row-major), in the\n"
    "                       order of the images; pixel centres at integer coordinates\n"
    "  --fallback R,G,B     the colour of the vertices no image sees (default 128,128,128)\n"
    "  --depth-tolerance T  depth agreement for visibility, a fraction of the model's\n"
    "                       bounding-box diagonal (default 0.005)\n"
    "  --ascii              ascii PLY instead of binary\n"
    "  --verbose            one progress line per image (given anyway once a run passes 1 s)\n"
    "\n"
    "Prints 'texture: vertices=N seen=S unseen=U images=K time_s=T' on stderr.\n";

bool parse_rgb(const std::string& s, uint8_t rgb[3]) {
    size_t at = 0;
    for (int k = 0; k < 3; ++k) {
        const size_t comma = k < 2 ? s.find(',', at) : s.size();
        if (comma == std::string::npos) return false;
        uint32_t v = 0;
        if (!parse_u32(s.substr(at, comma - at), v) || v > 255) return false;
        rgb[k] = (uint8_t)v;
        at = comma + 1;
    }
    return true;
}

}  // namespace

int cmd_texture(int argc, char** argv) {
    const char* cmd = "texture";
    Args args;
    if (const int rc =
            parse_command(cmd, kHelp, argc, argv, {"-o", "--images", "--cameras", "--fallback", "--depth-tolerance"},
                          {"--ascii", "--verbose", "--json"}, args);
        rc != kGoOn)
        return rc;
    std::string err;
    if (args.positional.size() != 1 || !args.has("-o") || !args.has("--images") || !args.has("--cameras"))
        return fail(cmd, kExitUsage, std::string("expected MODEL --images LIST --cameras F -o TEXTURED.ply\n") + kHelp);
    uint8_t fallback[3] = {128, 128, 128};
    if (args.has("--fallback") && !parse_rgb(args.get("--fallback"), fallback))
        return fail(cmd, kExitUsage, "--fallback must be R,G,B with each in 0..255, e.g. 128,128,128");
    dffd_render::TextureOptions topt;
    if (args.has("--depth-tolerance") &&
        (!parse_double(args.get("--depth-tolerance"), topt.depth_tolerance) || !(topt.depth_tolerance > 0)))
        return fail(cmd, kExitUsage, "--depth-tolerance must be a number > 0");
    const std::string out_path = args.get("-o");
    const dffd_io::MeshFormat* out_format = dffd_io::mesh_format_for(out_path);
    if (!out_format || !out_format->vertex_colors)
        return fail(cmd, kExitUsage, out_path + ": output must end in .ply (it carries the vertex colours)");
    if (const int rc = check_output(cmd, "-o", out_path); rc != kExitOk) return rc;

    const double t0 = now_seconds();
    const std::string model_path = args.positional[0], list_path = args.get("--images"),
                      cam_path = args.get("--cameras");
    dffd_io::Mesh model;
    if (!dffd_io::read_mesh(model_path, model, err)) return fail(cmd, kExitInput, err);
    std::vector<dffd_io::ListedImage> images;
    if (!dffd_io::read_image_list(list_path, images, err)) return fail(cmd, kExitInput, err);
    std::vector<double> cameras;
    if (!dffd_io::read_cameras(cam_path, cameras, err)) return fail(cmd, kExitInput, err);
    const size_t n_cams = cameras.size() / 12;
    if (n_cams != images.size())
        return fail(cmd, kExitInput,
                    list_path + " lists " + std::to_string(images.size()) +
                        (images.size() == 1 ? " image" : " images") + " but " + cam_path + " has " +
                        std::to_string(n_cams) + (n_cams == 1 ? " camera" : " cameras") +
                        " (one camera per image, in the same order)");

    dffd_render::TextureAccumulator acc(model, topt);
    const bool verbose = args.has("--verbose");
    for (size_t i = 0; i < images.size(); ++i) {
        dffd_io::PnmImage img;
        if (!dffd_io::read_image(images[i].path, img, err))
            return fail(cmd, kExitInput,
                        err + " (image " + std::to_string(i + 1) + ", " + list_path + ":" +
                            std::to_string(images[i].line) + ")");
        dffd_render::Camera cam;
        if (!dffd_render::make_camera(cameras.data() + 12 * i, img.width, img.height, cam, err))
            return fail(cmd, kExitInput, cam_path + ": camera " + std::to_string(i) + ": " + err);
        const size_t taken = acc.add_view(cam, img);
        if (verbose || now_seconds() - t0 > 1.0)
            std::fprintf(stderr, "dffd texture: image %zu/%zu %s (%ux%u): %zu vertices seen, %.2fs\n", i + 1,
                         images.size(), images[i].path.c_str(), img.width, img.height, taken, now_seconds() - t0);
    }
    std::vector<uint8_t> rgb;
    const size_t unseen = acc.finish(fallback, rgb);
    model.attributes.rgb = rgb;
    if (!dffd_io::write_ply(out_path, model, args.has("--ascii"), err)) return fail(cmd, kExitOutput, err);
    StatsLine line_out(args.has("--json"));
    line_out.printf("texture: vertices=%zu seen=%zu unseen=%zu images=%zu time_s=%.6f\n", model.vertex_count(),
                 model.vertex_count() - unseen, unseen, images.size(), now_seconds() - t0);
    line_out.end();
    if (unseen)
        std::fprintf(stderr, "dffd texture: %zu vertices seen by no image got the fallback colour %u,%u,%u\n", unseen,
                     fallback[0], fallback[1], fallback[2]);
    return kExitOk;
}

}  // namespace dffd_cli
