// The landmark vocabulary (worker/geometry/model/LANDMARKS.md) in the order the submit page
// offers it: the 12 required limb joints first, then the optional joints, extremities and
// facial points. `at` is where the point sits on the page's front-view figure (viewBox
// 0 0 100 200; the subject faces the viewer, so the subject's left is on the right).
// A joint centre is inside the body: its click is a ray, resolved against the scan's medial
// surface. Extremities and facial points lie on the surface (`surface`): their click is the
// point where the ray meets the scan (a ray grazing the top of the head passes far from any
// medial point, and registration refuses it). A joint that lies well off the medial surface
// (`side`: the spine at the back, the clavicles' inner ends at the front, where a frontal ray's
// medial point is 2-6 cm away) takes a second click from the side, +1 the subject's left or -1
// the right: its depth along the first ray, as paper section 3.2 lets the user adjust it.

const kSide = {vl1: 1, l_sternoclavicular: 1, r_sternoclavicular: -1};
const L = (name, hint, at, required = false) =>
  ({name, hint, at, required, side: kSide[name] || 0,
    surface: name.startsWith('fdp_') || name.endsWith('_tip') || name === 'head_top'});

export const kLandmarks = [
  L('l_shoulder', 'left shoulder joint centre (the subject\'s own left)', [66, 44], true),
  L('l_elbow', 'left elbow joint centre', [72, 72], true),
  L('l_wrist', 'left wrist joint centre', [76, 98], true),
  L('r_shoulder', 'right shoulder joint centre', [34, 44], true),
  L('r_elbow', 'right elbow joint centre', [28, 72], true),
  L('r_wrist', 'right wrist joint centre', [24, 98], true),
  L('l_hip', 'left hip joint centre (head of the femur)', [58, 100], true),
  L('l_knee', 'left knee joint centre', [59, 140], true),
  L('l_ankle', 'left ankle joint centre', [60, 180], true),
  L('r_hip', 'right hip joint centre (head of the femur)', [42, 100], true),
  L('r_knee', 'right knee joint centre', [41, 140], true),
  L('r_ankle', 'right ankle joint centre', [40, 180], true),
  L('head_top', 'top of the head', [50, 7]),
  L('skullbase', 'top of the neck (atlanto-occipital joint)', [50, 34]),
  L('humanoid_root', 'centre of the pelvis, between the hip joints', [50, 96]),
  // Clicked from the front, then from the side (`side`).
  L('vl1', 'first lumbar vertebra: the spine at the waist', [50, 78]),
  L('l_sternoclavicular', 'inner end of the left clavicle, at the top of the breastbone', [55, 42]),
  L('r_sternoclavicular', 'inner end of the right clavicle, at the top of the breastbone', [45, 42]),
  L('l_hand_tip', 'tip of the left middle finger', [78, 114]),
  L('r_hand_tip', 'tip of the right middle finger', [22, 114]),
  L('l_toe_tip', 'tip of the left foot', [62, 195]),
  L('r_toe_tip', 'tip of the right foot', [38, 195]),
  L('fdp_11.1', 'middle of the hairline on the forehead', [50, 11]),
  L('fdp_3.5', 'centre of the left pupil', [54.5, 18]),
  L('fdp_3.6', 'centre of the right pupil', [45.5, 18]),
  L('fdp_3.7', 'outer corner of the left eye', [57.5, 18]),
  L('fdp_3.11', 'inner corner of the left eye', [52, 18]),
  L('fdp_3.8', 'inner corner of the right eye', [48, 18]),
  L('fdp_3.12', 'outer corner of the right eye', [42.5, 18]),
  L('fdp_9.3', 'nose tip', [50, 22]),
  L('fdp_9.1', 'left nostril border', [52, 23.5]),
  L('fdp_9.2', 'right nostril border', [48, 23.5]),
  L('fdp_8.1', 'middle of the upper lip', [50, 26]),
  L('fdp_8.2', 'middle of the lower lip', [50, 28.5]),
  L('fdp_8.3', 'left mouth corner', [53.5, 27]),
  L('fdp_8.4', 'right mouth corner', [46.5, 27]),
  L('fdp_2.10', 'front of the chin (chin boss)', [50, 30.5]),
  L('fdp_2.1', 'bottom of the chin', [50, 32.5]),
];

// The front-view figure with `name`'s point marked, as SVG text.
export function figureSvg(name) {
  const bones = [[50, 34, 50, 96], [34, 44, 66, 44], [66, 44, 72, 72], [72, 72, 76, 98],
                 [76, 98, 78, 114], [34, 44, 28, 72], [28, 72, 24, 98], [24, 98, 22, 114],
                 [42, 100, 58, 100], [58, 100, 59, 140], [59, 140, 60, 180], [60, 180, 62, 195],
                 [42, 100, 41, 140], [41, 140, 40, 180], [40, 180, 38, 195]];
  const lm = kLandmarks.find((l) => l.name === name);
  const lines = bones.map(([a, b, c, d]) => `<line x1="${a}" y1="${b}" x2="${c}" y2="${d}"/>`);
  const dot = lm ? `<circle class="here" cx="${lm.at[0]}" cy="${lm.at[1]}" r="${lm.name.startsWith('fdp') ? 1.6 : 3.5}"/>` : '';
  return `<svg viewBox="0 0 100 200" class="figure"><g class="body"><circle cx="50" cy="20" r="13"/>${lines.join('')}</g>${dot}</svg>`;
}
