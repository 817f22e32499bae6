<PickedPoints>
 <point name="eye_l" x="-0.468684092" y="0.271201863" z="2.000000000"/>
 <point name="eye_r" x="1.468684092" y="-0.771201863" z="2.000000000"/>
 <point name="nose" x="1.310353913" y="0.217858050" z="1.421695900"/>
 <point name="chin" x="0.349418879" y="0.690651552" z="1.450000000"/>
 <point name="ear" x="0.995692202" y="0.671273322" z="1.660081300"/>
</PickedPoints>
<PickedPoints/>
