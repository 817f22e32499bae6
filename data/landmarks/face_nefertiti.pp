<!DOCTYPE PickedPoints>
<PickedPoints>
 <!-- five landmarks (the paper's picks: outer eye corners, nose tip, mouth corners; right and left are the subject's), vertices 114, 215, 87, 59, 258 of face_nefertiti.obj -->
 <DocumentData>
  <DataFileName name="face_nefertiti.obj"/>
 </DocumentData>
 <point x="-0.986869" y="0.73013" z="-0.471" name="right_eye_outer" active="1"/>
 <point x="1.17586" y="0.66013" z="-0.5285" name="left_eye_outer" active="1"/>
 <point x="0.091697" y="-0.24653" z="0.52693" name="nose_tip" active="1"/>
 <point x="-0.436573" y="-1.28856" z="0.01963" name="mouth_right" active="1"/>
 <point x="0.525382" y="-1.23511" z="0.03377" name="mouth_left" active="1"/>
</PickedPoints>
