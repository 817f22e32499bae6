<!DOCTYPE PickedPoints>
<PickedPoints>
 <DocumentData/>
 <point x="-0.525731" y="0.850651" z="0.000000" active="1" name="eye_l"/>
 <point x="0.525731" y="-0.850651" z="0.000000" active="1" name="eye_r"/>
 <point x="0.850651" y="0.000000" z="-0.525731" active="1" name="nose"/>
 <point x="0.309017" y="0.809017" z="-0.500000" active="1" name="chin"/>
 <point x="0.809017" y="0.500000" z="-0.309017" active="1" name="ear"/>
</PickedPoints>
