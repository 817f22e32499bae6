<!DOCTYPE PickedPoints>
<PickedPoints>
 <!-- five landmarks (the paper's picks: outer eye corners, nose tip, mouth corners; right and left are the subject's), vertices 839, 6448, 7588, 3000, 7601 of lion_head.obj -->
 <DocumentData>
  <DataFileName name="lion_head.obj"/>
 </DocumentData>
 <point x="-0.251956" y="0.129249" z="0.264497" name="right_eye_outer" active="1"/>
 <point x="0.103184" y="0.146012" z="0.297429" name="left_eye_outer" active="1"/>
 <point x="-0.0885974" y="-0.140521" z="0.49754" name="nose_tip" active="1"/>
 <point x="-0.102906" y="-0.237949" z="0.17924" name="mouth_right" active="1"/>
 <point x="0.053141" y="-0.228617" z="0.186279" name="mouth_left" active="1"/>
</PickedPoints>
