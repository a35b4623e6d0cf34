
Ñ{
  "points": {
    "l_ankle": [
      0.1,
      1.3000000000000003,
      0.02
    ],
    "l_elbow": [
      0.1,
      0.33999999999999997,
      0.02
    ],
    "l_hip": [
      0.1,
      0.82,
      0.02
    ],
    "l_knee": [
      0.1,
      1.06,
      0.02
    ],
    "l_shoulder": [
      0.1,
      0.1,
      0.02
    ],
    "l_wrist": [
      0.1,
      0.58,
      0.02
    ],
    "r_ankle": [
      0.1,
      1.4200000000000004,
      0.02
    ],
    "r_elbow": [
      0.1,
      0.45999999999999996,
      0.02
    ],
    "r_hip": [
      0.1,
      0.94,
      0.02
    ],
    "r_knee": [
      0.1,
      1.1800000000000002,
      0.02
    ],
    "r_shoulder": [
      0.1,
      0.22,
      0.02
    ],
    "r_wrist": [
      0.1,
      0.7,
      0.02
    ]
  },
  "rays": {
    "nose_tip": {
      "direction": [
        0.0,
        0.0,
        -1.0
      ],
      "origin": [
        0.0,
        1.7,
        1.0
      ]
    }
  },
  "units": "m"
}
	mannequin{"map": {"resolution": 1024}} †–*@aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa2booth-7-capture-0042