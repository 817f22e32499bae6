<!DOCTYPE PickedPoints>
<PickedPoints>
 <!-- five landmarks (the paper's picks: outer eye corners, nose tip, mouth corners; right and left are the subject's), vertices 3256, 5229, 4236, 9061, 8782 of mannequin_devil.off -->
 <DocumentData>
  <DataFileName name="mannequin_devil.off"/>
 </DocumentData>
 <point x="-5.963492" y="-10.555624" z="4.209048" name="right_eye_outer" active="1"/>
 <point x="6.786108" y="-10.892972" z="4.14012" name="left_eye_outer" active="1"/>
 <point x="0.008936" y="-16.714708" z="-1.434772" name="nose_tip" active="1"/>
 <point x="-3.890813" y="-10.846729" z="-6.184534" name="mouth_right" active="1"/>
 <point x="4.090075" y="-10.349506" z="-6.419514" name="mouth_left" active="1"/>
</PickedPoints>
