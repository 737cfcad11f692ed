# afford.curved_truth/1 -- the curved objects of the recorded organised frames, by eye.
#
# Annotated on 2026-12-18 (session 9) by the lead from each frame's colour image (depth rendered
# as grey for cape_tunnel) next to both paths' curved primitives. The boxes are pixel rectangles
# [x0, y0, x1, y1] (inclusive) in the depth image of the frame (640 x 480). 7-Scenes' colour and
# depth cameras are not registered, so its boxes have a margin of ~20-30 px. They describe what
# the frames show (a caption of the scene, like the manifests' `visible` lists); no data of the
# frames is stored here.
#
# kind: cylinder | sphere | curved (either counts) | ambiguous (a curved fit there is neither
#       right nor wrong: a conical lamp shade, a jug, a chair's cushions, rounded box edges)
# radius_m: the range of radii that describe the object (a fit outside it is false), or absent.
# Everything outside every box is flat (walls, floors, tables, boxes, books, square wooden legs
# and slats): a curved fit there is false.
# bench/curved_truth.py scores a run against this file; read its docstring for the rule.
schema: afford.curved_truth/1
# Frames that are one file of a scene, handed over alone (no manifest beside it: up estimated).
sources:
  grabber_0: pcl_grabber_sequence/pcd/frame_20121214T142255.814212.pcd
# Annotated after the session-9 tuning of the grid path's clutter pass (helper gridcurved set
# FACETS_MARGIN on the 12 frames above them): a check on frames nobody tuned on.
held_out: [seven_000040, seven_000100, seven_000300, seven_000490, grabber_0]
frames:
  pcl_office1:
    - {name: rolled paper by the cabinets, kind: cylinder, box: [465, 280, 530, 400], radius_m: [0.03, 0.12]}
    - {name: waste bin behind the desk, kind: cylinder, box: [135, 330, 185, 410], radius_m: [0.08, 0.25]}
    - {name: desk lamp shade (a cone), kind: ambiguous, box: [50, 240, 110, 305]}
    - {name: office chair, kind: ambiguous, box: [115, 340, 265, 480]}
    - {name: cloth bag on the floor, kind: ambiguous, box: [385, 380, 480, 480]}
  cape_tunnel:
    - {name: the tunnel's wall (a concave cylinder about the walkway), kind: cylinder, box: [0, 0, 639, 479], radius_m: [0.8, 3.0]}
  pcl_table_scene_mug:
    - {name: mug body, kind: cylinder, box: [325, 225, 470, 395], radius_m: [0.03, 0.05]}
    - {name: mug handle, kind: ambiguous, box: [435, 240, 495, 370]}
    - {name: dark objects at the back left (unclear), kind: ambiguous, box: [130, 0, 300, 180]}
  mosd_learn0: []
  mosd_learn33:
    - {name: bowl, kind: curved, box: [85, 215, 195, 300], radius_m: [0.04, 0.15]}
    - {name: yellow round container, kind: cylinder, box: [245, 200, 362, 318], radius_m: [0.05, 0.11]}
    - {name: round cookie tin, kind: cylinder, box: [150, 285, 305, 435], radius_m: [0.07, 0.14]}
    - {name: front mug, kind: cylinder, box: [358, 285, 430, 375], radius_m: [0.03, 0.05]}
    - {name: back mug, kind: cylinder, box: [415, 232, 484, 315], radius_m: [0.03, 0.05]}
  mosd_test24:
    - {name: crisps tube (lying), kind: cylinder, box: [158, 318, 378, 400], radius_m: [0.03, 0.05]}
  mosd_test55:
    - {name: bowl, kind: curved, box: [50, 165, 155, 250], radius_m: [0.04, 0.15]}
    - {name: round cookie tin, kind: cylinder, box: [5, 245, 165, 372], radius_m: [0.07, 0.14]}
    - {name: yellow round container, kind: cylinder, box: [305, 105, 390, 190], radius_m: [0.05, 0.11]}
    - {name: hexagonal carton (a prism), kind: ambiguous, box: [155, 225, 232, 345]}
    - {name: office chair, kind: ambiguous, box: [0, 0, 110, 170]}
    - {name: plastic bag, kind: ambiguous, box: [265, 10, 375, 105]}
    - {name: CD case, kind: ambiguous, box: [375, 400, 540, 479]}
  pcl_milk_cartoon_clorox:
    - {name: bleach bottle body, kind: cylinder, box: [395, 115, 505, 270], radius_m: [0.04, 0.09]}
    - {name: bleach bottle neck and cap, kind: cylinder, box: [418, 62, 484, 125], radius_m: [0.015, 0.045]}
    - {name: bleach bottle handle, kind: ambiguous, box: [462, 90, 502, 155]}
    - {name: detergent cap, kind: cylinder, box: [88, 128, 155, 190], radius_m: [0.02, 0.05]}
    - {name: detergent jug (rounded box), kind: ambiguous, box: [85, 140, 220, 310]}
    - {name: chair casters, kind: cylinder, box: [135, 10, 345, 80], radius_m: [0.01, 0.05]}
    - {name: chair base, kind: ambiguous, box: [30, 0, 360, 80]}
    - {name: bottle cap in the foreground, kind: cylinder, box: [25, 375, 215, 479], radius_m: [0.02, 0.12]}
  pcl_region_growing_rgb:
    - {name: six-pack of bottles, kind: cylinder, box: [310, 120, 435, 295], radius_m: [0.03, 0.06]}
    - {name: chair column and hub, kind: cylinder, box: [195, 60, 290, 155], radius_m: [0.015, 0.06]}
    - {name: chair casters, kind: cylinder, box: [130, 135, 345, 210], radius_m: [0.01, 0.05]}
    - {name: chair seat and back, kind: ambiguous, box: [150, 0, 330, 100]}
    - {name: drawer unit's leg, kind: ambiguous, box: [0, 150, 45, 245]}
    - {name: cloth on the right, kind: ambiguous, box: [575, 90, 639, 200]}
  seven_000000:
    - {name: mug on the table, kind: cylinder, box: [360, 145, 430, 210], radius_m: [0.03, 0.06]}
    - {name: pen cup on the counter, kind: cylinder, box: [320, 10, 370, 70], radius_m: [0.02, 0.06]}
  seven_000200:
    - {name: mug on the table, kind: cylinder, box: [340, 380, 415, 470], radius_m: [0.03, 0.06]}
  seven_000400:
    - {name: cup on the table (barrel-shaped), kind: curved, box: [45, 140, 125, 215], radius_m: [0.03, 0.07]}
    - {name: plastic box, rounded edges and chopsticks on it, kind: ambiguous, box: [180, 140, 340, 290]}
    - {name: game controller, kind: ambiguous, box: [255, 240, 395, 350]}
  # held out (see held_out above); cabinet handles and rails under 2 cm thick are not listed
  seven_000040:
    - {name: mug on the table, kind: cylinder, box: [415, 135, 490, 205], radius_m: [0.03, 0.06]}
    - {name: pen cup or photo frame on the counter (unclear at 3 m), kind: ambiguous, box: [360, 0, 450, 60]}
  seven_000100:
    - {name: chair's leather seat cushion, kind: ambiguous, box: [430, 290, 610, 450]}
  seven_000300:
    - {name: white mug on the table, kind: cylinder, box: [35, 195, 115, 275], radius_m: [0.03, 0.06]}
    - {name: cup on the table (barrel-shaped), kind: curved, box: [470, 270, 575, 360], radius_m: [0.03, 0.07]}
    - {name: pen cup on the counter, kind: cylinder, box: [150, 55, 210, 115], radius_m: [0.02, 0.06]}
    - {name: plastic box (rounded edges), kind: ambiguous, box: [580, 260, 639, 390]}
  seven_000490:
    - {name: white mug on the table, kind: cylinder, box: [105, 255, 175, 325], radius_m: [0.03, 0.06]}
    - {name: cup on the table (barrel-shaped), kind: curved, box: [440, 405, 545, 479], radius_m: [0.03, 0.07]}
    - {name: tap and pen cup on the counter, kind: ambiguous, box: [240, 70, 340, 160]}
  grabber_0:
    - {name: chrome tube frame at the back, kind: cylinder, box: [215, 0, 380, 60], radius_m: [0.008, 0.04]}
    - {name: chair caster on the right, kind: cylinder, box: [555, 235, 610, 300], radius_m: [0.01, 0.05]}
