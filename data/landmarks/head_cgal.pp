<!DOCTYPE PickedPoints>
<PickedPoints>
 <!-- five landmarks (the paper's picks: outer eye corners, nose tip, mouth corners; right and left are the subject's), vertices 444, 533, 800, 611, 703 of head_cgal.obj -->
 <DocumentData>
  <DataFileName name="head_cgal.obj"/>
 </DocumentData>
 <point x="-3.78738" y="12.59" z="-2.97963" name="right_eye_outer" active="1"/>
 <point x="-3.81837" y="12.59" z="2.93981" name="left_eye_outer" active="1"/>
 <point x="-6.81759" y="10.483" z="-0.01461" name="nose_tip" active="1"/>
 <point x="-6.17035" y="8.818" z="-1.12103" name="mouth_right" active="1"/>
 <point x="-6.11703" y="8.978" z="1.26338" name="mouth_left" active="1"/>
</PickedPoints>
