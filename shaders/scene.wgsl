// The scene as the viewer draws it: each patch's corners with the radiosity to show (linear
// RGB, W/m^2), scaled by the exposure and clamped; the target is an sRGB texture, so the
// hardware encodes it. An overlay colour blends over the light (groups, the selection), and
// patch edges are drawn from each corner's position within its patch.

struct View {
    view_projection: mat4x4<f32>,
    // x: exposure, y: edges on (1) or off (0), z: overlay strength, w: unused.
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> view: View;

struct VertexIn {
    @location(0) position: vec3<f32>,
    // (u, v, w): u and v run 0 to 1 across the patch; w is 1 - u - v in a triangle and 1 in a
    // quad, so an edge is where one of them reaches 0 (or u, v reach 1 in a quad).
    @location(1) corner: vec3<f32>,
    @location(2) radiosity: vec3<f32>,
    @location(3) overlay: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) corner: vec3<f32>,
    @location(1) radiosity: vec3<f32>,
    @location(2) overlay: vec4<f32>,
};

@vertex
fn vs_main(in: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = view.view_projection * vec4<f32>(in.position, 1.0);
    out.corner = in.corner;
    out.radiosity = in.radiosity;
    out.overlay = in.overlay;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    var colour = clamp(in.radiosity * view.params.x, vec3<f32>(0.0), vec3<f32>(1.0));
    colour = mix(colour, in.overlay.rgb, in.overlay.a * view.params.z);
    if (view.params.y > 0.5) {
        let c = in.corner;
        let distance = min(min(min(c.x, c.y), min(1.0 - c.x, 1.0 - c.y)), c.z);
        let width = fwidth(distance) * 1.2;
        let edge = 1.0 - smoothstep(0.0, width, distance);
        colour = mix(colour, vec3<f32>(0.05, 0.05, 0.05), edge * 0.6);
    }
    return vec4<f32>(colour, 1.0);
}
