import { describe, expect, it } from 'vitest';
import { TangentHandles } from '../src/morph/TangentHandles.js';

// A viewport without WebGL: the handles only need its canvas, a render request and a projection.
function fakeViewport() {

	return {
		canvas: { addEventListener() {}, removeEventListener() {}, setPointerCapture() {}, releasePointerCapture() {} },
		controls: { enabled: true },
		requestRender() {},
		project: () => ( { x: 0, y: 0 } ),
	};

}

function features( n ) {

	return Array.from( { length: n }, ( _, i ) => ( { feature: i, a: [ i, 0, 0 ], b: [ i, 1, 0 ] } ) );

}

const opacities = ( h, feature ) => h.features.find( ( f ) => f.feature === feature ).objects.map( ( o ) => o.material.opacity );

describe( 'TangentHandles focus', () => {

	it( 'keeps every handle solid when there are few features', () => {

		const h = new TangentHandles( fakeViewport() ).setFeatures( features( 3 ) );
		for ( const f of [ 0, 1, 2 ] ) expect( h.opacityOf( f ) ).toBe( 1 );
		expect( opacities( h, 1 ).slice( 0, 4 ) ).toEqual( [ 1, 1, 1, 1 ] );

	} );

	it( 'fades all but the focused feature when there are many', () => {

		const h = new TangentHandles( fakeViewport() ).setFeatures( features( 24 ) );
		expect( h.opacityOf( 5 ) ).toBeLessThan( 0.5 );
		h.focusFeature( 5 );
		expect( h.opacityOf( 5 ) ).toBe( 1 );
		expect( opacities( h, 5 )[ 0 ] ).toBe( 1 );
		expect( opacities( h, 6 )[ 0 ] ).toBeLessThan( 0.5 );
		// the focus survives a rebuild (new tangents from the server)
		h.setFeatures( features( 24 ) );
		expect( opacities( h, 5 )[ 0 ] ).toBe( 1 );
		expect( opacities( h, 7 )[ 0 ] ).toBeLessThan( 0.5 );

	} );

} );
