<!DOCTYPE PickedPoints>
<PickedPoints>
 <!-- five landmarks (the paper's picks: outer eye corners, nose tip, mouth corners; right and left are the subject's), vertices 715, 2987, 1994, 1083, 2655 of head_man.obj -->
 <DocumentData>
  <DataFileName name="head_man.obj"/>
 </DocumentData>
 <point x="-0.0581813" y="-0.0660815" z="0.427366" name="right_eye_outer" active="1"/>
 <point x="-0.00216631" y="-0.0689087" z="0.427501" name="left_eye_outer" active="1"/>
 <point x="-0.0289678" y="-0.0869796" z="0.404906" name="nose_tip" active="1"/>
 <point x="-0.0444729" y="-0.0628351" z="0.383074" name="mouth_right" active="1"/>
 <point x="-0.0139649" y="-0.064101" z="0.382614" name="mouth_left" active="1"/>
</PickedPoints>
