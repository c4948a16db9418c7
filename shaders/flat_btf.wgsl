// Flat-BTF decoder: packed-VDIM indirection + normal / diffuse shading.
// Mirrors crates/btf-gpu/src/shading.rs function by function (the single source of truth).
// Bindings: see shaders/README.md.

struct Frame {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,       // xyz
    light: vec4<f32>,     // xyz = unit vector towards the light, w = intensity
    reserved: vec4<f32>,  // 0 (the Phong lobe is in specular_tex)
    tile: vec4<f32>,      // xy = repeat, zw = uv offset
    vdim_a: vec4<f32>,    // N, theta_max, alpha_u, beta_u
    vdim_b: vec4<f32>,    // alpha_v, beta_v, 0, 0
    flags: vec4<u32>,     // vdim on, specular on, subtexel on, encode sRGB
};

@group(0) @binding(0) var<uniform> frame: Frame;

@group(1) @binding(0) var vdim_tex: texture_2d<f32>;      // packed [d, dx, dy, 0]
@group(1) @binding(1) var reference_tex: texture_2d<f32>; // R (Rg32Float), textureLoad only
@group(1) @binding(2) var normal_tex: texture_2d<f32>;    // tile-frame normals (Rgba16Float)
@group(1) @binding(3) var diffuse_tex: texture_2d<f32>;   // linear albedo (Rgba16Float)
@group(1) @binding(4) var clamp_sampler: sampler;         // linear, clamp-to-edge
@group(1) @binding(5) var repeat_sampler: sampler;        // linear, repeat
@group(1) @binding(6) var specular_tex: texture_2d<f32>;  // Phong ks (rgb), exponent (a); 1x1 or MxM

const TINY: f32 = 1e-20;
const TAU: f32 = 6.283185307179586;
const MAX_EXPONENT: f32 = 10000.0;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) uv: vec2<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) uv: vec2<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var o: VertexOut;
    o.clip = frame.view_proj * vec4<f32>(v.position, 1.0);
    o.world = v.position;
    o.normal = v.normal;
    o.tangent = v.tangent;
    o.uv = v.uv;
    return o;
}

fn normalize_or(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let l2 = dot(v, v);
    if (l2 < TINY) {
        return fallback;
    }
    return v * (1.0 / sqrt(l2));
}

fn srgb_encode(x: f32) -> f32 {
    if (x <= 0.0031308) {
        return 12.92 * x;
    }
    return 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

// value = intensity (kd + ks (e+2)/2 max(0, r.v)^e) min(n.l, 1); 0 if l.z <= 0 or n.l <= 0.
// Mirrors btf_core::brdf::phong (the one CPU home of the formula) via shading.rs: shade.
fn shade(n: vec3<f32>, l: vec3<f32>, v: vec3<f32>, kd: vec3<f32>, spec: vec4<f32>) -> vec3<f32> {
    let nl = dot(n, l);
    if (l.z <= 0.0 || nl <= 0.0) {
        return vec3<f32>(0.0);
    }
    var f = kd;
    if (frame.flags.y != 0u) {
        let rv = clamp(2.0 * nl * dot(n, v) - dot(l, v), 0.0, 1.0);
        if (rv > 0.0) {
            let e = clamp(spec.w, 0.0, MAX_EXPONENT);
            let lobe = (e + 2.0) * 0.5 * pow(rv, e);
            f = f + spec.xyz * lobe;
        }
    }
    return frame.light.w * (f * min(nl, 1.0));
}

@fragment
fn fs_main(i: VertexOut) -> @location(0) vec4<f32> {
    // tile frame (shading.rs: tile_frame)
    let n = normalize_or(i.normal, vec3<f32>(0.0, 0.0, 1.0));
    let v_world = normalize_or(frame.eye.xyz - i.world, n);
    if (dot(n, v_world) <= 0.0) {
        discard;
    }
    let t0 = i.tangent.xyz;
    let t1 = t0 - n * dot(n, t0);
    var alt = vec3<f32>(n.z, 0.0, -n.x);
    if (abs(n.x) < 0.9) {
        alt = vec3<f32>(0.0, -n.z, n.y);
    }
    let t = normalize_or(t1, normalize_or(alt, vec3<f32>(1.0, 0.0, 0.0)));
    var w = 1.0;
    if (i.tangent.w < 0.0) {
        w = -1.0;
    }
    let b = w * cross(n, t);
    let v = vec3<f32>(dot(v_world, t), dot(v_world, b), dot(v_world, n));
    let lw = frame.light.xyz;
    let l = vec3<f32>(dot(lw, t), dot(lw, b), dot(lw, n));

    // tile position and indirection (shading.rs: view_angles, vdim_texture_coords, indirection)
    let tile = fract(i.uv * frame.tile.xy + frame.tile.zw);
    var st = tile;
    if (frame.flags.x != 0u) {
        let theta = acos(clamp(v.z, -1.0, 1.0));
        var phi = atan2(v.y, v.x);
        if (phi < 0.0) {
            phi = phi + TAU;
        }
        let nres = frame.vdim_a.x;
        var fphi = phi / TAU;
        if (fphi >= 1.0) {
            fphi = 0.0;
        }
        let fth = clamp(theta / frame.vdim_a.y, 0.0, 1.0);
        let bi = clamp(floor(tile.x * nres), 0.0, nres - 1.0);
        let bj = clamp(floor(tile.y * nres), 0.0, nres - 1.0);
        let uv = vec2<f32>(
            (bi + frame.vdim_a.z * fphi + frame.vdim_a.w) / nres,
            (bj + frame.vdim_b.x * fth + frame.vdim_b.y) / nres,
        );
        let texel = textureSampleLevel(vdim_tex, clamp_sampler, uv, 0.0).xyz;
        let r = textureLoad(reference_tex, vec2<i32>(i32(bi), i32(bj)), 0).xy;
        let l2 = dot(texel.yz, texel.yz);
        var delta = vec2<f32>(cos(phi), sin(phi));
        if (l2 >= TINY) {
            delta = texel.yz * (1.0 / sqrt(l2));
        }
        st = r + texel.x * delta;
        if (frame.flags.z != 0u) {
            st = st + tile - (vec2<f32>(bi, bj) + 0.5) / nres;
        }
    }

    // Flat-BTF fetch and shading
    let nm = textureSampleLevel(normal_tex, repeat_sampler, st, 0.0).xyz;
    let nt = normalize_or(nm, vec3<f32>(0.0, 0.0, 1.0));
    let kd = textureSampleLevel(diffuse_tex, repeat_sampler, st, 0.0).xyz;
    let spec = textureSampleLevel(specular_tex, repeat_sampler, st, 0.0);
    let value = clamp(shade(nt, l, v, kd, spec), vec3<f32>(0.0), vec3<f32>(1.0));
    if (frame.flags.w != 0u) {
        return vec4<f32>(srgb_encode(value.x), srgb_encode(value.y), srgb_encode(value.z), 1.0);
    }
    return vec4<f32>(value, 1.0);
}
