// The angles of the lecture at a probed point, from the vectors the probe reply gives (N, V per
// point; L, R per light): theta between N and L, alpha between R and V (or, for Blinn's
// highlight, between N and H), and the plane of N and L the vector diagram is drawn in.

export const dot3 = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
export const cross3 = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const scaled3 = (a, s) => a.map((x) => x * s);
const minus3 = (a, b) => a.map((x, i) => x - b[i]);
const length3 = (a) => Math.sqrt(dot3(a, a));
export const unit3 = (a) => { const n = length3(a); return n > 0 ? scaled3(a, 1 / n) : a; };
export const degrees = (radians) => (radians * 180) / Math.PI;
// The angle between unit vectors whose dot product is ``cosine``, in degrees.
export const angleOf = (cosine) => degrees(Math.acos(Math.min(1, Math.max(-1, cosine))));

// The plane of N and L: an orthonormal (right, up = N, out) with L = sin(theta) right +
// cos(theta) up. Where L is along N the plane is the one of N and V (or any through N).
function planeOf(N, L, V) {
  let right = minus3(L, scaled3(N, dot3(N, L)));
  if (length3(right) < 1e-9) right = minus3(V, scaled3(N, dot3(N, V)));
  if (length3(right) < 1e-9) right = Math.abs(N[0]) < 0.9 ? cross3(N, [1, 0, 0]) : cross3(N, [0, 1, 0]);
  right = unit3(right);
  return {right, up: N, out: cross3(right, N)};
}

// What the diagram and the curves show for light ``l`` (a probe sample's lights[j]) at sample
// ``s``: the angles in degrees, their cosines, the vectors in the plane's coordinates [right, up],
// and V's angle out of the plane.
export function lightGeometry(s, l, specular) {
  const N = s.N, V = s.V, L = l.L, R = l.R;
  const plane = planeOf(N, L, V);
  const inPlane = (v) => [dot3(v, plane.right), dot3(v, plane.up)];
  const cosTheta = dot3(N, L);
  const H = unit3(L.map((x, i) => x + V[i]));
  // the specular angle: R against V (the lecture's), or N against H (Blinn's)
  const cosAlpha = specular === "blinn" ? dot3(N, H) : dot3(R, V);
  return {
    theta: angleOf(cosTheta), cosTheta, alpha: angleOf(cosAlpha), cosAlpha, blinn: specular === "blinn",
    N: [0, 1], L: inPlane(L), R: inPlane(R), V: inPlane(V), H: inPlane(H),
    vOut: degrees(Math.asin(Math.min(1, Math.abs(dot3(V, plane.out))))),
    hOut: degrees(Math.asin(Math.min(1, Math.abs(dot3(H, plane.out))))),
    d: l.d,
  };
}

// The angle (degrees) between a spot light's axis D (its direction, not necessarily unit) and the
// ray from the light to the point, whose cosine is -L.D: what Warn's spot factor is a function of.
export const spotAngle = (L, D) => angleOf(-dot3(L, unit3(D)));
